// A real `qpgesture serve` on free loopback ports with the default database, and a
// synthetic-speaker take to speak (WAV and transcript, made by `synth-corpus`). No dependencies,
// so the JavaScript client's tests use it too.
import { spawn, spawnSync } from 'node:child_process';
import { createServer } from 'node:net';
import { existsSync, mkdirSync, readdirSync, createWriteStream } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

export const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '..', '..');
export const BINARY = process.env.QPGESTURE_BIN ?? join(REPO, 'target', 'release', 'qpgesture');
/** Where logs and screenshots go (git-ignored); docs/page.png is copied from here by hand. */
export const SHOTS = process.env.QPGESTURE_SCREENSHOTS ?? join(REPO, 'target', 'page-tests');

/** Why a server cannot be started here, or null. */
export function serverMissing() {
  if (!existsSync(BINARY)) return `no ${BINARY}: run scripts/setup.sh (or cargo build --release)`;
  if (!existsSync(join(REPO, 'models', 'default', 'synthetic.qpgdb'))) return 'no models/default/synthetic.qpgdb: run scripts/setup.sh';
  return null;
}

export function freePort() {
  return new Promise((ok, fail) => {
    const s = createServer();
    s.once('error', fail);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => ok(port));
    });
  });
}

/** `qpgesture serve` on free loopback ports; resolves once it prints that it is serving. Its
 * output goes to `logName` under SHOTS (the `log` of the result). */
export async function startServer(extraArgs = [], { logName = 'server.log' } = {}) {
  const [http, grpc] = [await freePort(), await freePort()];
  mkdirSync(SHOTS, { recursive: true });
  const logPath = join(SHOTS, logName);
  const log = createWriteStream(logPath);
  const child = spawn(BINARY, ['serve', '--http-addr', `127.0.0.1:${http}`, '--grpc-addr', `127.0.0.1:${grpc}`, ...extraArgs], { cwd: REPO, stdio: ['ignore', 'pipe', 'pipe'] });
  child.stderr.pipe(log);
  await new Promise((ok, fail) => {
    const timer = setTimeout(() => fail(new Error(`the server did not start within 120 s (see ${logPath})`)), 120000);
    let out = '';
    child.stdout.on('data', (d) => {
      out += d;
      log.write(d);
      if (out.includes('qpgesture serving')) {
        clearTimeout(timer);
        ok();
      }
    });
    child.once('exit', (code) => {
      clearTimeout(timer);
      fail(new Error(`the server exited with ${code} before serving (see ${logPath})`));
    });
  });
  // For work on the page: QPGESTURE_PAGE_FROM_DISK=1 puts web/scripts/dev-server.mjs in front,
  // serving the page from the working tree instead of the copy compiled into the binary.
  let url = `http://127.0.0.1:${http}`;
  let dev = null;
  if (process.env.QPGESTURE_PAGE_FROM_DISK) {
    const port = await freePort();
    dev = spawn(process.execPath, [join(REPO, 'web', 'scripts', 'dev-server.mjs'), '--port', String(port), '--server', url], { stdio: ['ignore', 'pipe', 'inherit'] });
    await new Promise((ok) => dev.stdout.once('data', ok));
    url = `http://127.0.0.1:${port}`;
  }
  return {
    url,
    log: logPath,
    async stop() {
      dev?.kill();
      if (child.exitCode !== null) return;
      const exited = new Promise((ok) => child.once('exit', ok));
      child.kill('SIGTERM');
      const timer = setTimeout(() => child.kill('SIGKILL'), 15000);
      await exited;
      clearTimeout(timer);
    },
  };
}

/** A synthetic-speaker take, held out of the default database (another seed): WAV + transcript. */
export function makeTake(dir, seconds = 10) {
  const out = join(dir, 'take');
  const r = spawnSync(BINARY, ['synth-corpus', '--out', out, '--minutes', String(seconds / 60), '--take-seconds', String(seconds), '--seed', '11'], { cwd: REPO, encoding: 'utf8' });
  if (r.status !== 0) throw new Error(`synth-corpus failed: ${r.stderr}`);
  const files = readdirSync(out);
  const wav = files.find((f) => f.endsWith('.wav'));
  const stem = wav.slice(0, -4);
  const transcript = files.find((f) => f.startsWith(stem) && /\.(TextGrid|tsv|json)$/.test(f) && !f.endsWith('.rules.json'));
  return { wav: join(out, wav), transcript: transcript ? join(out, transcript) : null };
}


/** A new API key in the key file `file` (made if missing) by `qpgesture keys add`, which prints
 * it; `extra` are its flags (`--streams N`, `--databases A,B`). */
export function addKey(file, name, ...extra) {
  const r = spawnSync(BINARY, ['keys', 'add', '--file', file, '--name', name, ...extra], { encoding: 'utf8' });
  if (r.status !== 0) throw new Error(`keys add failed: ${r.stderr}`);
  return r.stdout.trim();
}
