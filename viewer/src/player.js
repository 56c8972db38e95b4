// kinegraph player: the public entry of the viewer's playback modules, one import for the
// tablet viewer's tests and the editor's previews (the import map's "kinegraph-player").
//
//   codec.js           the package format: manifest check, block views, one frame's decoding
//   viewer-package.js  a package held in the page: frame lookup tables, resident blocks, memory
//   block-loader.js    fetching the manifest and blocks (in order, or by need within a budget)
//   block-order.js     which blocks the player may show soonest (the streaming order)
//   playback-model.js  waits, plans and routes of the /2 playback rules (min-heap.js)
//   graph-player.js    the state machine that steps the motion graph frame by frame

export { FORMAT, FORMATS, parseManifest, blockViews, decodeFrame, colorRunIndex, expandRunsFrame, expandPaletteRange, decodeMortonFrame } from './codec.js';
export { ViewerPackage } from './viewer-package.js';
export { loadPackage } from './block-loader.js';
export { blockOrder } from './block-order.js';
export { PlaybackModel, modelFromManifest, playbackModelOf } from './playback-model.js';
export { GraphPlayer } from './graph-player.js';
