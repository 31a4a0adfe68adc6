// qpgesture-client: stream speech to a qpgesture server, receive gestures.
export { GestureStream, StreamError, CLOSE_CODES, WS_PROTOCOL, WS_KEY_PROTOCOL_PREFIX, authHeaders, checkApiKey, fetchInfo, streamUrl } from './stream.js';
export { Session } from './session.js';
export { toBvh, parseSkeletonBvh, quatToEuler } from './bvh.js';
export { parseTranscript } from './transcript.js';
export { parseWav, WavError } from './wav.js';
export { feedWav, wavConfig } from './feed.js';
