#!/usr/bin/env bash
# The clients' and the page's tests: the Python client (its own pinned venv, installed from
# clients/python as a user would), the JavaScript client and the page in Debian's headless
# Chromium (node_modules from web/package-lock.json by npm ci). Installs what they need; the
# server tests start target/release/qpgesture serve themselves (scripts/setup.sh builds it).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cache="${QPGESTURE_CACHE:-$HOME/.cache/qpgesture}"
cd "$repo"
step() { printf '\n==> %s\n' "$*"; }

step "Chromium (Debian) for the browser tests"
if [ ! -x /usr/bin/chromium ]; then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq chromium
fi
/usr/bin/chromium --version 2>/dev/null | tail -1

step "Node.js packages (web/package-lock.json)"
node -e 'const [a]=process.versions.node.split(".").map(Number); if (a < 20) { console.error(`Node.js ${process.versions.node}: 20 or later is needed`); process.exit(1) }'
lock_hash="$(sha256sum web/package-lock.json | cut -c1-12)"
if [ ! -f web/node_modules/.lock-"$lock_hash" ]; then
  (cd web && npm ci --no-audit --no-fund --loglevel=error)
  touch web/node_modules/.lock-"$lock_hash"
fi
node web/scripts/vendor.mjs --check

step "Python client (clients/python)"
client_hash="$(cat clients/python/pyproject.toml | sha256sum | cut -c1-12)"
venv="$cache/client-venv-$client_hash"
if [ ! -f "$venv/.complete" ]; then
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install -q --upgrade pip
  touch "$venv/.created"
fi
# Reinstalled each run (no dependencies fetched once installed), so the tests see this tree.
"$venv/bin/python" -m pip install -q "./clients/python[test,stubs]"
touch "$venv/.complete"
(cd clients/python && "$venv/bin/python" -m pytest -q -rs tests)

step "JavaScript client (clients/js) and the page in Chromium (web/tests)"
node --experimental-websocket --test --test-concurrency=1 clients/js/test/ web/tests/
