// Messages of the viewer in English and Japanese, chosen by the browser's language.

export const MESSAGES = {
	en: {
		loading: 'Loading…',
		loadingMotion: 'loading…',
		pause: 'Pause',
		play: 'Play',
		resetView: 'Reset view',
		skeleton: 'Skeleton',
		scan: 'Scan QR',
		close: 'Close',
		switching: ( name, s ) => `Switching to “${ name }” in ${ s.toFixed( 1 ) } s`,
		switchingNow: ( name ) => `Switching to “${ name }”…`,
		unreachable: ( name ) => `“${ name }” cannot be reached from here`,
		notFound: 'This link is unknown. Check the address or scan the code again; the author can make a new link.',
		revoked: 'This animation is no longer shared: its author revoked the link.',
		offlineNoCopy: 'No network connection, and this animation has not been saved on this device yet. Connect to the network and try again.',
		offlineCopy: 'Offline — playing the copy saved on this device.',
		networkLost: 'The network connection was lost. Motions already loaded keep playing; the rest loads when the connection is back.',
		failed: ( why ) => `The animation could not be loaded (${ why }). Try again later.`,
		noWebGL: 'This browser cannot show 3D graphics (WebGL is off or missing).',
		scanHint: 'Point the camera at an exhibit’s QR code',
		scanNoCamera: 'The camera could not be opened. Allow camera access, or open the code with the camera app.',
		scanNotOurs: 'This code is not a kinegraph viewer link.',
		retry: 'Try again',
		hint: 'Drag to turn · pinch to zoom · two fingers to move',
		attract: 'Touch the screen to choose a motion',
		notYet: 'not reachable yet — loading',
		notFromHere: 'not reachable from here',
	},
	ja: {
		loading: '読み込み中…',
		loadingMotion: '読み込み中…',
		pause: '一時停止',
		play: '再生',
		resetView: '視点を戻す',
		skeleton: '骨格',
		scan: 'QR を読む',
		close: '閉じる',
		switching: ( name, s ) => `「${ name }」に ${ s.toFixed( 1 ) } 秒後に切り替わります`,
		switchingNow: ( name ) => `「${ name }」に切り替え中…`,
		unreachable: ( name ) => `ここから「${ name }」には移れません`,
		notFound: 'このリンクは見つかりません。アドレスを確かめるか、もう一度コードを読み取ってください。作者が新しいリンクを作れます。',
		revoked: 'このアニメーションの公開は終了しました(作者がリンクを取り消しました)。',
		offlineNoCopy: 'ネットワークにつながっていません。このアニメーションはまだこの端末に保存されていません。接続してからもう一度お試しください。',
		offlineCopy: 'オフライン — この端末に保存された内容を再生しています。',
		networkLost: 'ネットワーク接続が切れました。読み込み済みの動きは再生を続け、残りは接続が戻ると読み込みます。',
		failed: ( why ) => `アニメーションを読み込めませんでした(${ why })。しばらくしてからお試しください。`,
		noWebGL: 'このブラウザは 3D 表示(WebGL)に対応していないか、無効になっています。',
		scanHint: '展示の QR コードにカメラを向けてください',
		scanNoCamera: 'カメラを開けませんでした。カメラの使用を許可するか、カメラアプリでコードを開いてください。',
		scanNotOurs: 'このコードは kinegraph ビューアのリンクではありません。',
		retry: '再試行',
		hint: 'ドラッグで回転・ピンチで拡大・2 本指で移動',
		attract: '画面にふれて動きを選んでください',
		notYet: 'まだ移れません(読み込み中)',
		notFromHere: 'ここからは移れません',
	},
};

/** 'ja' when the browser prefers Japanese, else 'en'. */
export function pickLanguage( languages ) {

	for ( const l of languages || [] ) {

		const p = String( l ).toLowerCase();
		if ( p.startsWith( 'ja' ) ) return 'ja';
		if ( p.startsWith( 'en' ) ) return 'en';

	}

	return 'en';

}
