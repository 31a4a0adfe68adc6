// For working on the page without rebuilding the binary (which compiles the page in): serves
// web/app, web/vendor and clients/js/src from disk as `serve` would, and passes everything else
// (the API and the WebSocket) to a running server.
//   node web/scripts/dev-server.mjs [--port 8090] [--server http://127.0.0.1:8080]
import { createServer, request } from 'node:http';
import { connect } from 'node:net';
import { readFile } from 'node:fs/promises';
import { dirname, join, normalize } from 'node:path';
import { fileURLToPath } from 'node:url';
import { parseArgs } from 'node:util';

const { values } = parseArgs({ options: { port: { type: 'string', default: '8090' }, server: { type: 'string', default: 'http://127.0.0.1:8080' } } });
const repo = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const upstream = new URL(values.server);
const TYPES = { '.js': 'text/javascript; charset=utf-8', '.css': 'text/css; charset=utf-8', '.html': 'text/html; charset=utf-8' };
const ROOTS = [['/app/', 'web/app/'], ['/vendor/', 'web/vendor/'], ['/clients/js/src/', 'clients/js/src/']];

function local(path) {
  if (path === '/') return join(repo, 'web/app/index.html');
  const root = ROOTS.find(([url]) => path.startsWith(url));
  if (!root) return null;
  const file = normalize(join(repo, root[1], path.slice(root[0].length)));
  return file.startsWith(join(repo, root[1])) ? file : null;
}

const server = createServer(async (req, res) => {
  const path = new URL(req.url, 'http://x').pathname;
  const file = local(path);
  if (file) {
    try {
      const body = await readFile(file);
      res.writeHead(200, { 'content-type': TYPES[file.slice(file.lastIndexOf('.'))] ?? 'text/plain; charset=utf-8', 'cache-control': 'no-cache' });
      res.end(body);
    } catch {
      res.writeHead(404).end(`${path} is not a file of the page\n`);
    }
    return;
  }
  const forward = request({ host: upstream.hostname, port: upstream.port, method: req.method, path: req.url, headers: req.headers }, (up) => {
    res.writeHead(up.statusCode, up.headers);
    up.pipe(res);
  });
  forward.on('error', (e) => res.writeHead(502).end(`the server at ${values.server}: ${e.message}\n`));
  req.pipe(forward);
});

server.on('upgrade', (req, socket, head) => {
  const up = connect(Number(upstream.port), upstream.hostname, () => {
    const headers = Object.entries(req.headers).map(([k, v]) => `${k}: ${v}`).join('\r\n');
    up.write(`${req.method} ${req.url} HTTP/1.1\r\n${headers}\r\n\r\n`);
    up.write(head);
    socket.pipe(up).pipe(socket);
  });
  up.on('error', () => socket.destroy());
  socket.on('error', () => up.destroy());
});

server.listen(Number(values.port), '127.0.0.1', () => console.log(`the page from disk at http://127.0.0.1:${values.port}/ (API: ${values.server})`));
