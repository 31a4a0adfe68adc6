// A gesture stream over the server's WebSocket (`/v1/stream`): send a config, audio, words and
// the end; read the server's messages (header, step, warning, end) with `for await`.
// Works in browsers and in Node >= 22 (global WebSocket); Node 20 needs `--experimental-websocket`
// or a WebSocket class passed as `options.WebSocket` (such as the `ws` package's).

/** An error the server reported (`code` is its kind, such as `invalid_input`), or a failed
 * connection (`code` `connect_failed`, `closed`). `closeCode` is the WebSocket close code. */
export class StreamError extends Error {
  constructor(code, message, closeCode = null) {
    super(message);
    this.name = 'StreamError';
    this.code = code;
    this.closeCode = closeCode;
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

/** `http://host:8080` or `ws://host:8080` (any path) to the stream's `ws://host:8080/v1/stream`. */
export function streamUrl(base) {
  const url = new URL(base);
  if (url.protocol === 'http:') url.protocol = 'ws:';
  if (url.protocol === 'https:') url.protocol = 'wss:';
  if (!url.pathname.endsWith('/v1/stream')) url.pathname = '/v1/stream';
  return url.toString();
}

/** `GET /v1/info`: the server's version, databases, limits and active streams. */
export async function fetchInfo(base, fetchImpl = globalThis.fetch) {
  const url = new URL('/v1/info', base.replace(/^ws/, 'http'));
  const response = await fetchImpl(url);
  if (!response.ok) throw new StreamError('info_failed', `GET ${url}: HTTP ${response.status}`);
  return response.json();
}

export class GestureStream {
  /**
   * Opens a stream and sends its config (a StreamConfig in proto3 JSON naming, such as
   * `{sampleRate: 16000, encoding: 'PCM_S16LE', frameFormat: 'FRAME_FORMAT_QUATERNIONS'}`).
   * Resolves once the socket is open; rejects with a StreamError when it cannot connect (a full
   * server answers the upgrade with HTTP 429, which a browser reports only as a failure).
   */
  static open(base, config, options = {}) {
    const WS = options.WebSocket ?? globalThis.WebSocket;
    if (!WS) {
      throw new StreamError(
        'no_websocket',
        'no WebSocket here: Node 20 needs --experimental-websocket (Node 22 has one), or pass options.WebSocket',
      );
    }
    const socket = new WS(streamUrl(base));
    socket.binaryType = 'arraybuffer';
    return new Promise((resolve, reject) => {
      const failed = (event) => {
        const code = event?.code ?? null;
        reject(new StreamError('connect_failed', `could not open ${streamUrl(base)}` + (code ? ` (close ${code})` : ''), code));
      };
      socket.addEventListener('error', failed, { once: true });
      socket.addEventListener('close', failed, { once: true });
      socket.addEventListener('open', () => {
        socket.removeEventListener('error', failed);
        socket.removeEventListener('close', failed);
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
