// Server messages in the author's language: the server sends a code and its parameters
// (backend/kinegraph/messages.py) beside the English sentence it keeps for scripts; each code has
// an English and a Japanese text here (tests/web/editor/messages.test.mjs fails when one is
// missing). A code unknown here (a newer server) shows the server's English.

import { LANG } from './i18n.js';

const list = ( v ) => ( Array.isArray( v ) ? v.join( ', ' ) : String( v ) );
const pairs = ( v ) => ( Array.isArray( v ) ? v.map( ( p ) => ( Array.isArray( p ) ? `${ p[ 0 ] } → ${ p[ 1 ] }` : String( p ) ) ).join( ', ' ) : String( v ) );
const ratio = ( r, en ) => ( r === null || r === undefined ? '' : en ? `, ${ Number( r ).toFixed( 1 ) } x the threshold` : `、しきい値の ${ Number( r ).toFixed( 1 ) } 倍` );

export const SERVER_MESSAGES = {
	en: {
		not_found: ( p ) => `There is no ${ p.what } with id “${ p.id }”.`,
		invalid_input: ( p ) => p.detail,
		'auth.bad_header': () => 'The token must be sent as “Authorization: Bearer <token>”.',
		'auth.needs_token': () => 'Sign in with an account token first.',
		'auth.unknown_token': () => 'This token is unknown or was revoked.',
		'auth.scope': ( p ) => `A ${ p.kind } token may not do this (it needs the “${ p.scope }” permission).`,
		invalid_request: ( p ) => `Some values are missing or wrong: ${ list( p.fields ) }.`,
		'upload.too_large': ( p ) => `The file is larger than the limit of ${ Number( p.limit ).toLocaleString( 'en' ) } bytes.`,
		'upload.empty': () => 'The uploaded file is empty.',
		'upload.option_not_taken': ( p ) => `${ p.file }: ${ p.reason }; leave that upload option unset for this file.`,
		'upload.unreadable': ( p ) => `The file could not be read: ${ p.reason }`,
		'upload.no_motion': ( p ) => `${ p.file }: no motion was found in the file.`,
		'upload.no_usable_frame': ( p ) => `${ p.file }: none of the ${ p.frames } frames of “${ p.name }” has a tracked skeleton, and there is no point cloud; nothing was stored.`,
		'motion.in_use': ( p ) => `The motion is used by the animation(s) ${ list( p.animations ) }; remove it from them first.`,
		'motion.nothing_to_change': () => 'Nothing to change.',
		'motion.frame_range': ( p ) => `Frames ${ p.start }–${ p.stop } are outside the motion (0–${ p.frames }).`,
		'animation.not_built': () => 'The animation has not been built yet; build it first.',
		'animation.unknown_motions': ( p ) => `Unknown motion(s) ${ list( p.ids ) }; upload them first.`,
		'animation.motion_twice': () => 'A motion is chosen twice.',
		'animation.no_edits': () => 'There are no edits to apply.',
		'share.unknown_animation': ( p ) => `There is no animation with id “${ p.id }”.`,
		'share.not_built': () => 'The animation has not been built yet; build it before publishing.',
		'share.revoked_update': () => 'This link was revoked; publish a new one.',
		'share.no_version': () => 'The animation has no built version.',
		'share.revoked': () => 'This link was revoked.',
		'job.already_ended': ( p ) => `The job has already ended (${ p.status }).`,
		'heatmap.unknown_motion': ( p ) => `${ p.name } = ${ p.id } is not a motion of this graph; choose one of ${ list( p.ids ) }.`,
		'export.format': ( p ) => `Exports are made as ${ list( p.formats ) }, not “${ p.format }”.`,
		'export.motion_and_route': () => 'Choose either one motion or a route, not both.',
		'export.unknown_motion': ( p ) => `There is no motion “${ p.id }” in this graph; choose one of ${ list( p.ids ) }.`,
		'export.empty_route': () => 'The route is empty; choose the motions it visits.',
		'export.unknown_route_motions': ( p ) => `The route names motions this graph does not have: ${ list( p.unknown ) }; it has ${ list( p.ids ) }.`,
		'export.unreachable': ( p ) => `${ p.target } cannot be reached from ${ p.source } in this graph (see its health); leave it out of the route or change the graph.`,
		'export.video_options': () => 'Width, height and frame rate apply to the video formats (MP4, GIF, WebP) only.',
		'export.not_found': ( p ) => `There is no export “${ p.id }” of this animation.`,
		'export.running': ( p ) => `The export is still ${ p.status } (${ p.stage }, ${ p.percent } %); download it once it has succeeded.`,
		'export.ended': ( p ) => `The export ended ${ p.status }: ${ p.error }; start it again.`,
		'export.no_file': ( p ) => `This export has no file “${ p.name }”; it has ${ list( p.files ) }.`,
		'heatmap.no_skeletons': () => 'This version has no stored skeletons for heat maps; build the animation again.',
		'package.no_file': ( p ) => `There is no package file “${ p.name }”.`,
		'package.no_file_start': ( p ) => `There is no package file “${ p.name }”; start from manifest.json.`,
		'package.none': () => 'This version has no tablet package; build the animation again.',
		'agent.info_too_large': () => 'The capture agent sent too much status information (over 8 KiB).',
		'agent.start_needs_name': () => 'Give the take a name before starting it.',
		'agent.no_command': ( p ) => `The capture agent has no command ${ p.id }.`,
		'agent.not_its_capture': ( p ) => `Capture ${ p.id } was not opened by this capture agent.`,
		'job.failed': ( p ) => p.detail,
		'job.internal': ( p ) => `Internal error (${ p.kind }): ${ p.detail }. Please report it.`,
		'job.unknown_kind': ( p ) => `Unknown job kind “${ p.kind }”.`,
		'job.animation_deleted': () => 'The animation of this job was deleted.',
		'job.motions_deleted': ( p ) => `Motion(s) ${ list( p.ids ) } of the animation were deleted; edit the animation’s motion list.`,
		'job.version_gone': () => 'The version these edits apply to no longer exists; build the animation again.',
		'job.deleted_during_build': () => 'The animation was deleted while it was being built.',
		'job.package_failed': ( p ) => `The graph was built, but the tablet package could not be made (${ p.reason }).`,
		'body.motion_deleted': ( p ) => `Motion ${ p.id } was deleted before its body was rendered.`,
		'body.has_cloud': ( p ) => `“${ p.name }” has a point cloud already; a synthetic body is only made for a take without one.`,
		'body.not_wanted': ( p ) => `“${ p.name }” no longer wants this synthetic body.`,
		'body.changed': () => 'The motion changed while its body was rendered; nothing was stored.',
		'body.missing_joints': ( p ) => `The synthetic actor needs all 20 Kinect v1 joints; “${ p.name }” lacks ${ list( p.missing ) }.`,
		'body.no_skeleton': ( p ) => `“${ p.name }” has no frame with a skeleton to pose the synthetic actor.`,
		// health: the server's own English wording (scripts and the command line print the same sentences)
		'health.unusable_transition': ( p ) => `transition ${ p.source } -> ${ p.target } (frame ${ p.from_frame } -> ${ p.to_frame }) can never be taken: no way into ${ p.source } passes frame ${ p.from_frame } before it`,
		'health.lands_after_loop': ( p ) => `transition ${ p.source } -> ${ p.target } lands at frame ${ p.to_frame }, after ${ p.target }'s loop end ${ p.loop_end }: the player plays on and cuts back to the loop start`,
		'health.bridge_join': ( p ) => `bridge ${ p.source } -> ${ p.target } (frame ${ p.from_frame } -> ${ p.to_frame }) was synthesized to connect the graph: cost ${ Number( p.cost_per_joint ).toFixed( 3 ) } m per joint${ ratio( p.threshold_ratio, true ) }, blended over ${ Number( p.blend_s ).toFixed( 2 ) } s`,
		'health.bridge_shortcut': ( p ) => `bridge ${ p.source } -> ${ p.target } (frame ${ p.from_frame } -> ${ p.to_frame }) was synthesized to shorten switch waits: cost ${ Number( p.cost_per_joint ).toFixed( 3 ) } m per joint${ ratio( p.threshold_ratio, true ) }, blended over ${ Number( p.blend_s ).toFixed( 2 ) } s`,
		'health.no_loop': ( p ) => `${ p.motion } has no loop: it plays through once, then the player heads back to a motion with a loop`,
		'health.dead_end': ( p ) => `${ p.motion } is a dead end: no other motion can be reached from it, so a viewer who reaches it cannot switch away`,
		'health.unreachable': ( p ) => `${ p.motion } is unreachable: no other motion leads to it`,
		'health.no_way': ( p ) => `no way from ${ Array.isArray( p.pairs ) ? p.pairs.map( ( q ) => ( Array.isArray( q ) ? `${ q[ 0 ] } to ${ q[ 1 ] }` : String( q ) ) ).join( ', ' ) : p.pairs }`,
		'health.pairs_missing': ( p ) => `${ p.missing } of ${ p.pairs } ordered motion pairs have no way between them`,
	},
	ja: {
		not_found: ( p ) => `ID「${ p.id }」の${ { motion: 'モーション', animation: 'アニメーション', job: 'ジョブ', share: '公開リンク', token: 'トークン', capture: '収録', agent: 'エージェント' }[ p.what ] || p.what }は見つかりません。`,
		invalid_input: ( p ) => `入力を受け付けられませんでした(${ p.detail })。`,
		'auth.bad_header': () => 'トークンは「Authorization: Bearer <トークン>」の形で送ってください。',
		'auth.needs_token': () => '先にアカウントトークンでサインインしてください。',
		'auth.unknown_token': () => 'このトークンは存在しないか、取り消されています。',
		'auth.scope': ( p ) => `${ p.kind } トークンではこの操作はできません(「${ p.scope }」の権限が必要です)。`,
		invalid_request: ( p ) => `入力されていないか正しくない値があります:${ list( p.fields ) }。`,
		'upload.too_large': ( p ) => `ファイルが上限の ${ Number( p.limit ).toLocaleString( 'ja' ) } バイトを超えています。`,
		'upload.empty': () => 'アップロードされたファイルが空です。',
		'upload.option_not_taken': ( p ) => `${ p.file }:このファイルの形式ではその設定は使えません(${ p.reason })。アップロードの設定を「自動」に戻してください。`,
		'upload.unreadable': ( p ) => `ファイルを読み込めませんでした(${ p.reason })。`,
		'upload.no_motion': ( p ) => `${ p.file }:ファイルにモーションが見つかりません。`,
		'upload.no_usable_frame': ( p ) => `${ p.file }:「${ p.name }」の ${ p.frames } フレームのどれにも追跡された骨格がなく、点群もありません。何も保存していません。`,
		'motion.in_use': ( p ) => `このモーションはアニメーション ${ list( p.animations ) } で使われています。先にそこから外してください。`,
		'motion.nothing_to_change': () => '変更する内容がありません。',
		'motion.frame_range': ( p ) => `フレーム ${ p.start }–${ p.stop } はモーションの範囲(0–${ p.frames })の外です。`,
		'animation.not_built': () => 'アニメーションはまだ構築されていません。先に構築してください。',
		'animation.unknown_motions': ( p ) => `モーション ${ list( p.ids ) } が見つかりません。先にアップロードしてください。`,
		'animation.motion_twice': () => '同じモーションが二度選ばれています。',
		'animation.no_edits': () => '適用する修正がありません。',
		'share.unknown_animation': ( p ) => `ID「${ p.id }」のアニメーションは見つかりません。`,
		'share.not_built': () => 'アニメーションはまだ構築されていません。公開する前に構築してください。',
		'share.revoked_update': () => 'このリンクは取り消されています。新しく公開してください。',
		'share.no_version': () => 'アニメーションに構築済みの版がありません。',
		'share.revoked': () => 'このリンクは取り消されています。',
		'job.already_ended': ( p ) => `ジョブはすでに終了しています(${ { succeeded: '成功', failed: '失敗', cancelled: '取り消し' }[ p.status ] || p.status })。`,
		'job.failed': ( p ) => `処理に失敗しました(${ p.detail })。`,
		'heatmap.unknown_motion': ( p ) => `${ p.name } = ${ p.id } はこのグラフのモーションではありません。${ list( p.ids ) } から選んでください。`,
		'export.format': ( p ) => `書き出しの形式は ${ list( p.formats ) } です(“${ p.format }” は使えません)。`,
		'export.motion_and_route': () => 'モーションを一つ選ぶか、経路を選ぶか、どちらか一方にしてください。',
		'export.unknown_motion': ( p ) => `このグラフにモーション “${ p.id }” はありません。${ list( p.ids ) } から選んでください。`,
		'export.empty_route': () => '経路が空です。通るモーションを選んでください。',
		'export.unknown_route_motions': ( p ) => `経路にこのグラフにないモーションがあります:${ list( p.unknown ) }。グラフにあるのは ${ list( p.ids ) } です。`,
		'export.unreachable': ( p ) => `このグラフでは ${ p.source } から ${ p.target } へ移れません(健全性を参照)。経路から外すか、グラフを直してください。`,
		'export.video_options': () => '幅・高さ・フレームレートは動画の形式(MP4、GIF、WebP)だけの設定です。',
		'export.not_found': ( p ) => `このアニメーションに書き出し “${ p.id }” はありません。`,
		'export.running': ( p ) => `書き出しはまだ ${ p.status } です(${ p.stage }、${ p.percent } %)。完了してからダウンロードしてください。`,
		'export.ended': ( p ) => `書き出しは ${ p.status } で終わりました:${ p.error }。もう一度始めてください。`,
		'export.no_file': ( p ) => `この書き出しにファイル “${ p.name }” はありません。あるのは ${ list( p.files ) } です。`,
		'heatmap.no_skeletons': () => 'この版にはヒートマップ用の骨格が保存されていません。アニメーションをもう一度構築してください。',
		'package.no_file': ( p ) => `パッケージのファイル「${ p.name }」はありません。`,
		'package.no_file_start': ( p ) => `パッケージのファイル「${ p.name }」はありません。manifest.json から読み込んでください。`,
		'package.none': () => 'この版にはタブレット用のパッケージがありません。アニメーションをもう一度構築してください。',
		'agent.info_too_large': () => '収録エージェントの状態情報が大きすぎます(8 KiB 超)。',
		'agent.start_needs_name': () => '収録を始める前に名前を付けてください。',
		'agent.no_command': ( p ) => `収録エージェントにコマンド ${ p.id } はありません。`,
		'agent.not_its_capture': ( p ) => `収録 ${ p.id } はこの収録エージェントが開いたものではありません。`,
		'job.internal': ( p ) => `内部エラー(${ p.kind }:${ p.detail })。報告してください。`,
		'job.unknown_kind': ( p ) => `不明な種類のジョブです(${ p.kind })。`,
		'job.animation_deleted': () => 'このジョブのアニメーションは削除されました。',
		'job.motions_deleted': ( p ) => `アニメーションのモーション ${ list( p.ids ) } が削除されました。アニメーションのモーション一覧を直してください。`,
		'job.version_gone': () => 'この修正を適用する版がもうありません。アニメーションをもう一度構築してください。',
		'job.deleted_during_build': () => '構築中にアニメーションが削除されました。',
		'job.package_failed': ( p ) => `グラフは構築できましたが、タブレット用のパッケージを作れませんでした(${ p.reason })。`,
		'body.motion_deleted': ( p ) => `体を描く前にモーション ${ p.id } が削除されました。`,
		'body.has_cloud': ( p ) => `「${ p.name }」にはすでに点群があります。合成の体は点群のない収録にだけ付けます。`,
		'body.not_wanted': ( p ) => `「${ p.name }」にはもう合成の体が求められていません。`,
		'body.changed': () => '体を描いている間にモーションが変わりました。何も保存していません。',
		'body.missing_joints': ( p ) => `合成の人物には Kinect v1 の 20 関節すべてが必要です。「${ p.name }」には ${ list( p.missing ) } がありません。`,
		'body.no_skeleton': ( p ) => `「${ p.name }」には合成の人物に姿勢を付ける骨格のあるフレームがありません。`,
		'health.unusable_transition': ( p ) => `遷移 ${ p.source } → ${ p.target }(フレーム ${ p.from_frame } → ${ p.to_frame })は決して使われません。${ p.source } に入るどの経路もその前にフレーム ${ p.from_frame } を通りません。`,
		'health.lands_after_loop': ( p ) => `遷移 ${ p.source } → ${ p.target } はフレーム ${ p.to_frame } に着きますが、これは ${ p.target } のループの終わり ${ p.loop_end } の後です。再生はそのまま進んでからループの始めに戻ります。`,
		'health.bridge_join': ( p ) => `ブリッジ ${ p.source } → ${ p.target }(フレーム ${ p.from_frame } → ${ p.to_frame })はグラフをつなぐために作られました。関節あたり ${ Number( p.cost_per_joint ).toFixed( 3 ) } m${ ratio( p.threshold_ratio, false ) }、${ Number( p.blend_s ).toFixed( 2 ) } 秒かけて混ぜます。`,
		'health.bridge_shortcut': ( p ) => `ブリッジ ${ p.source } → ${ p.target }(フレーム ${ p.from_frame } → ${ p.to_frame })は切り替えの待ち時間を短くするために作られました。関節あたり ${ Number( p.cost_per_joint ).toFixed( 3 ) } m${ ratio( p.threshold_ratio, false ) }、${ Number( p.blend_s ).toFixed( 2 ) } 秒かけて混ぜます。`,
		'health.no_loop': ( p ) => `${ p.motion } にはループがありません。一度通して再生した後、ループのあるモーションに戻ります。`,
		'health.dead_end': ( p ) => `${ p.motion } は行き止まりです。ここから他のモーションへ移れないため、ここに来た閲覧者は切り替えられません。`,
		'health.unreachable': ( p ) => `${ p.motion } にはどのモーションからも移れません。`,
		'health.no_way': ( p ) => `移る経路のない組み合わせ:${ pairs( p.pairs ) }。`,
		'health.pairs_missing': ( p ) => `順序付きのモーションの組 ${ p.pairs } 組のうち ${ p.missing } 組には経路がありません。`,
	},
};

/** The text of a server message { code, params } (or an error answer { detail, code, params }) in `lang`. */
export function serverText( m, lang = LANG ) {

	if ( ! m ) return '';
	const f = m.code && ( SERVER_MESSAGES[ lang ] || SERVER_MESSAGES.en )[ m.code ];
	if ( f ) return f( m.params || {} );
	if ( typeof m.detail === 'string' ) return m.detail;
	if ( m.detail !== undefined ) return JSON.stringify( m.detail );
	return m.text || m.code || '';

}

/** A failed job's error in `lang` (its code when it has one, else the server's English). */
export function jobErrorText( job, lang = LANG ) {

	if ( ! job ) return '';
	if ( job.error_code ) return serverText( { code: job.error_code, params: job.error_params || {}, detail: job.error }, lang );
	return job.error || job.status || '';

}
