// qpgesture-client: stream speech to a qpgesture server, receive gestures.
export { GestureStream, StreamError, CLOSE_CODES, streamUrl, fetchInfo } from './stream.js';
export { Session } from './session.js';
export { toBvh, parseSkeletonBvh, quatToEuler } from './bvh.js';
export { parseTranscript } from './transcript.js';
export { parseWav, WavError } from './wav.js';
export { feedWav, wavConfig } from './feed.js';
