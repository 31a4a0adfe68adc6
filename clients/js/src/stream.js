// A gesture stream over the server's WebSocket (`/v1/stream`): send a config, audio, words and
// the end; read the server's messages (header, step, warning, end) with `for await`.
// Works in browsers and in Node >= 22 (global WebSocket); Node 20 needs `--experimental-websocket`
// or a WebSocket class passed as `options.WebSocket` (such as the `ws` package's).
//
// API keys (docs/SECURITY.md): HTTP calls send `authorization: Bearer KEY`; a browser cannot set
// a WebSocket's headers, so a stream offers the subprotocols `qpgesture.v1` and `bearer.KEY`
// and the server answers with `qpgesture.v1`. A key is never put in an error message.

/** An error the server reported (`code` is its kind, such as `invalid_input`), or a failed
 * connection (`code` `connect_failed`, `unauthenticated`, `closed`). `closeCode` is the
 * WebSocket close code, `status` the HTTP status of a refused request. */
export class StreamError extends Error {
  constructor(code, message, closeCode = null) {
    super(message);
    this.name = 'StreamError';
    this.code = code;
    this.closeCode = closeCode;
    this.status = null;
    /** After a failed connection, GET /v1/info's answer when it gave one (to say why). */
    this.info = null;
  }
}

/** What the server's close codes mean (docs/API.md, "Errors" and "WebSocket"). */
export const CLOSE_CODES = {
  1000: 'normal end',
  1002: 'protocol error',
  1006: 'connection lost',
  1007: 'bad input',
  1008: 'not found or timed out',
  1009: 'message too big',
  1011: 'server error',
  1013: 'server full, shutting down or the client read too slowly',
};

/** The stream's subprotocol, which the server answers with when a key is offered beside it. */
export const WS_PROTOCOL = 'qpgesture.v1';
/** A key offered as a subprotocol: `bearer.KEY`. */
export const WS_KEY_PROTOCOL_PREFIX = 'bearer.';

/** A subprotocol is an HTTP token (RFC 6455 section 4.1, RFC 9110 section 5.6.2): these only. */
const TOKEN_CHARS = /^[!#$%&'*+\-.^_`|~0-9A-Za-z]$/;

/**
 * `apiKey` when it can travel as a `bearer.KEY` subprotocol and a Bearer header; null for no key
 * (undefined or null). Throws a StreamError (`bad_api_key`) that says what is wrong and where,
 * never the key.
 */
export function checkApiKey(apiKey) {
  if (apiKey === undefined || apiKey === null) return null;
  if (typeof apiKey !== 'string') throw new StreamError('bad_api_key', `the API key must be a string, not ${typeof apiKey}`);
  if (apiKey === '') throw new StreamError('bad_api_key', 'the API key is empty (leave it out for a server without keys)');
  const chars = [...apiKey];
  const at = chars.findIndex((c) => !TOKEN_CHARS.test(c));
  if (at >= 0) {
    const what = /\s/.test(chars[at]) ? 'a space or line break' : 'a character';
    throw new StreamError(
      'bad_api_key',
      `the API key has ${what} at position ${at + 1} of ${chars.length} that a key cannot hold: a key is ASCII letters, digits and !#$%&'*+-.^_\`|~ (it goes to the server as a WebSocket subprotocol)`,
    );
  }
  return apiKey;
}

/** The headers an HTTP call sends for `apiKey` (checked; none without a key). */
export function authHeaders(apiKey) {
  const key = checkApiKey(apiKey);
  return key === null ? {} : { authorization: `Bearer ${key}` };
}

/** `http://host:8080` or `ws://host:8080` (any path) to the stream's `ws://host:8080/v1/stream`. */
export function streamUrl(base) {
  const url = new URL(base);
  if (url.protocol === 'http:') url.protocol = 'ws:';
  if (url.protocol === 'https:') url.protocol = 'wss:';
  if (!url.pathname.endsWith('/v1/stream')) url.pathname = '/v1/stream';
  return url.toString();
}

/** What a 401 means, as the client was called. */
const refusedKey = (apiKey) => (apiKey == null
  ? 'the server needs an API key (HTTP 401): give one (the apiKey option)'
  : 'the server refused the API key (HTTP 401): it is wrong, or no longer in the server\'s key file');

/**
 * `GET /v1/info`: the server's version, databases, limits and active streams. `options.apiKey`
 * is sent as `authorization: Bearer KEY`; `options.fetch` replaces the global fetch (a function
 * in its place, as older callers pass it, is taken as that). A 401 rejects with a StreamError
 * `unauthenticated`, another failure with `info_failed`; `status` holds the HTTP status.
 */
export async function fetchInfo(base, options = {}) {
  const { apiKey = null, fetch: fetchImpl = globalThis.fetch } = typeof options === 'function' ? { fetch: options } : options;
  const headers = authHeaders(apiKey);
  const url = new URL('/v1/info', base.replace(/^ws/, 'http'));
  const response = await fetchImpl(url, { headers });
  if (!response.ok) {
    const error = response.status === 401
      ? new StreamError('unauthenticated', `GET ${url}: ${refusedKey(apiKey)}`)
      : new StreamError('info_failed', `GET ${url}: HTTP ${response.status}${await serverMessage(response)}`);
    error.status = response.status;
    throw error;
  }
  return response.json();
}

/** `: MESSAGE` of a JSON error body (`{error, message}`), or nothing. */
async function serverMessage(response) {
  try {
    const body = await response.json();
    return typeof body?.message === 'string' ? `: ${body.message}` : '';
  } catch {
    return '';
  }
}

/**
 * Why a stream could not be opened. A browser sees an upgrade the server refused (401 for a
 * missing or wrong key, 429 for a full server or a key whose streams are all open) only as a
 * failed connection, so GET /v1/info (with the same key) tells a refused key from the rest.
 */
async function connectError(url, closeCode, { apiKey, base, fetchImpl }) {
  const closed = closeCode ? ` (close ${closeCode})` : '';
  let info = null;
  let probe = null;
  if (fetchImpl) {
    try {
      info = await fetchInfo(base, { apiKey, fetch: fetchImpl });
    } catch (e) {
      probe = e;
    }
  }
  if (probe?.code === 'unauthenticated') {
    const error = new StreamError('unauthenticated', `could not open ${url}: ${refusedKey(apiKey)}`, closeCode);
    error.status = 401;
    return error;
  }
  let why;
  if (info) {
    why = `the server refused the stream: it may be full (HTTP 429, ${info.activeStreams} of ${info.limits?.maxStreams} streams running)${apiKey == null ? '' : ', or the API key\'s streams may all be open (429)'}, or this page's origin may not be allowed (403)`;
  } else {
    why = `is the server running there?${apiKey == null ? '' : ' If it is, the API key may be missing or wrong (a refused key shows here only as a failed connection)'}`;
  }
  const error = new StreamError('connect_failed', `could not open ${url}${closed}: ${why}`, closeCode);
  error.info = info;
  return error;
}

export class GestureStream {
  /**
   * Opens a stream and sends its config (a StreamConfig in proto3 JSON naming, such as
   * `{sampleRate: 16000, encoding: 'PCM_S16LE', frameFormat: 'FRAME_FORMAT_QUATERNIONS'}`).
   * Resolves once the socket is open; rejects with a StreamError when it cannot connect:
   * `unauthenticated` when the server wants a key or refused the one given, `connect_failed`
   * otherwise (see connectError). Options: `apiKey` (sent as the `bearer.KEY` subprotocol; a key
   * that cannot be one throws `bad_api_key` at once), `WebSocket` (the class to use), `fetch`
   * (for GET /v1/info after a failed connection; the global one by default).
   */
  static open(base, config, options = {}) {
    const WS = options.WebSocket ?? globalThis.WebSocket;
    if (!WS) {
      throw new StreamError(
        'no_websocket',
        'no WebSocket here: Node 20 needs --experimental-websocket (Node 22 has one), or pass options.WebSocket',
      );
    }
    const apiKey = checkApiKey(options.apiKey);
    const url = streamUrl(base);
    const socket = apiKey === null ? new WS(url) : new WS(url, [WS_PROTOCOL, WS_KEY_PROTOCOL_PREFIX + apiKey]);
    socket.binaryType = 'arraybuffer';
    const fetchImpl = options.fetch ?? globalThis.fetch;
    return new Promise((resolve, reject) => {
      let settled = false;
      const failed = (event) => {
        if (settled) return;
        settled = true;
        connectError(url, event?.code ?? null, { apiKey, base, fetchImpl }).then(reject);
      };
      socket.addEventListener('error', failed, { once: true });
      socket.addEventListener('close', failed, { once: true });
      socket.addEventListener('open', () => {
        socket.removeEventListener('error', failed);
        socket.removeEventListener('close', failed);
        settled = true;
        const stream = new GestureStream(socket);
        stream.#sendJson({ type: 'config', ...config });
        resolve(stream);
      }, { once: true });
    });
  }

  #socket;
  #queue = [];
  #waiting = null;
  #done = false;
  #error = null;

  constructor(socket) {
    this.#socket = socket;
    /** The StreamHeader once it has come (skeleton, fps, latency). */
    this.header = null;
    /** The close code and reason once the socket has closed. */
    this.closed = null;
    socket.addEventListener('message', (event) => this.#onMessage(event));
    socket.addEventListener('close', (event) => this.#onClose(event));
  }

  #onMessage(event) {
    if (typeof event.data !== 'string') return;
    let message;
    try {
      message = JSON.parse(event.data);
    } catch (e) {
      this.#error = new StreamError('bad_message', `the server sent a text frame that is not JSON: ${e.message}`);
      this.#socket.close(1002);
      return;
    }
    if (message.type === 'header') this.header = message;
    if (message.type === 'error') {
      this.#error = new StreamError(message.code, message.message);
      return;
    }
    this.#push(message);
  }

  #onClose(event) {
    this.closed = { code: event.code, reason: event.reason };
    if (this.#error) {
      this.#error.closeCode = event.code;
    } else if (event.code !== 1000) {
      const what = CLOSE_CODES[event.code] ?? 'closed';
      this.#error = new StreamError('closed', `the stream closed with ${event.code} (${what})${event.reason ? ': ' + event.reason : ''}`, event.code);
    }
    this.#done = true;
    this.#wake();
  }

  #push(message) {
    this.#queue.push(message);
    this.#wake();
  }

  #wake() {
    if (this.#waiting) {
      const resolve = this.#waiting;
      this.#waiting = null;
      resolve();
    }
  }

  #sendJson(value) {
    this.#socket.send(JSON.stringify(value));
  }

  /** Whether the socket takes messages still. */
  get open() {
    return this.#socket.readyState === 1;
  }

  /** Bytes queued in the socket not yet sent: a client pacing itself may wait on it. */
  get bufferedAmount() {
    return this.#socket.bufferedAmount;
  }

  /** Audio in the configured encoding (an ArrayBuffer, a typed array or a Node Buffer). */
  sendAudio(bytes) {
    this.#socket.send(bytes);
  }

  /** A transcript word, seconds from the stream's start, in order of start. */
  sendWord({ text, start, end }) {
    this.#sendJson({ type: 'word', text, start, end });
  }

  /** No more audio or words: the server finishes the last steps and sends its end. */
  end() {
    this.#sendJson({ type: 'end' });
  }

  /** Closes the socket now (leaving mid-stream drops the session on the server). */
  close() {
    this.#socket.close(1000);
  }

  /** The next server message, or null after the last; throws the StreamError that ended it. */
  async next() {
    for (;;) {
      if (this.#queue.length) return this.#queue.shift();
      if (this.#done) {
        if (this.#error) throw this.#error;
        return null;
      }
      await new Promise((resolve) => {
        this.#waiting = resolve;
      });
    }
  }

  async *[Symbol.asyncIterator]() {
    for (;;) {
      const message = await this.next();
      if (message === null) return;
      yield message;
    }
  }
}
