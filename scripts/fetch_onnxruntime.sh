#!/usr/bin/env bash
# Fetch the ONNX Runtime 1.31.1 shared library that the Rust crate loads at run time (`ort` with
# `load-dynamic`) into `.runtime/onnxruntime/` at the repository root.
#
# The library comes from the `onnxruntime==1.31.1` wheel on PyPI (`pip download`, no install).
# If the models' virtual environment (models/.venv) already has that version installed, its copy
# is used instead of a download. Either way the file is checked against the sha256 that the
# wheel's own RECORD lists for it, and on Linux x86_64 also against the hash pinned below.
#
# Idempotent: when the library is already in place with the right hash it does nothing.
# Usage: scripts/fetch_onnxruntime.sh [--force]
# Environment: PYTHON (default python3).
set -euo pipefail

VERSION="1.31.1"
# sha256 of onnxruntime/capi/libonnxruntime.so.1.31.1 in the manylinux_2_28_x86_64 wheel.
PINNED_LINUX_X86_64="fc44112fbe06d7d689c57e11d3862031f64711007e4ee020f8eed5185fd2c1d3"

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DEST_DIR="$ROOT/.runtime/onnxruntime"
PYTHON="${PYTHON:-python3}"
FORCE=0
for arg in "$@"; do
    case "$arg" in
        --force) FORCE=1 ;;
        -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
        *) echo "fetch_onnxruntime.sh: unknown argument: $arg" >&2; exit 2 ;;
    esac
done

case "$(uname -s)" in
    Linux) LIB="libonnxruntime.so.$VERSION"; LINK="libonnxruntime.so" ;;
    Darwin) LIB="libonnxruntime.$VERSION.dylib"; LINK="libonnxruntime.dylib" ;;
    *) echo "fetch_onnxruntime.sh: unsupported OS $(uname -s)" >&2; exit 1 ;;
esac
PINNED=""
if [ "$(uname -s)-$(uname -m)" = "Linux-x86_64" ]; then PINNED="$PINNED_LINUX_X86_64"; fi

if ! command -v "$PYTHON" >/dev/null 2>&1; then
    echo "fetch_onnxruntime.sh: $PYTHON not found (needed for pip download); install python3 and python3-pip" >&2
    exit 1
fi

sha256_of() { "$PYTHON" -c 'import hashlib,sys; print(hashlib.sha256(open(sys.argv[1],"rb").read()).hexdigest())' "$1"; }

DEST="$DEST_DIR/$LIB"
STAMP="$DEST.sha256"
if [ "$FORCE" = 0 ] && [ -f "$DEST" ] && [ -f "$STAMP" ]; then
    have="$(sha256_of "$DEST")"
    want="$(cat "$STAMP")"
    if [ "$have" = "$want" ] && { [ -z "$PINNED" ] || [ "$have" = "$PINNED" ]; }; then
        ln -sf "$LIB" "$DEST_DIR/$LINK"
        echo "ONNX Runtime $VERSION already in place: $DEST"
        exit 0
    fi
    echo "fetch_onnxruntime.sh: $DEST has sha256 $have, expected $want; fetching again" >&2
fi

TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT

# extract.py SOURCE LIB OUT PINNED: SOURCE is a wheel (.whl) or a site-packages directory.
# Copies onnxruntime/capi/LIB to OUT after checking it against the RECORD hash (and PINNED).
cat >"$TMP/extract.py" <<'PY'
import base64, glob, hashlib, os, sys, zipfile
src, lib, out, pinned = sys.argv[1:5]
member = "onnxruntime/capi/" + lib
if src.endswith(".whl"):
    z = zipfile.ZipFile(src)
    record_name = next(n for n in z.namelist() if n.endswith(".dist-info/RECORD"))
    record = z.read(record_name).decode()
    data = z.read(member)
else:
    records = glob.glob(os.path.join(src, "onnxruntime-*.dist-info", "RECORD"))
    if len(records) != 1:
        sys.exit(f"no single onnxruntime RECORD in {src}")
    record = open(records[0]).read()
    data = open(os.path.join(src, member), "rb").read()
want = None
for line in record.splitlines():
    parts = line.rsplit(",", 2)
    if len(parts) == 3 and parts[0] == member and parts[1].startswith("sha256="):
        b64 = parts[1][len("sha256="):]
        want = base64.urlsafe_b64decode(b64 + "=" * (-len(b64) % 4)).hex()
if want is None:
    sys.exit(f"{member} is not listed in the wheel's RECORD")
have = hashlib.sha256(data).hexdigest()
if have != want:
    sys.exit(f"{member}: sha256 {have} differs from the RECORD's {want}")
if pinned and have != pinned:
    sys.exit(f"{member}: sha256 {have} differs from the pinned {pinned}")
with open(out, "wb") as f:
    f.write(data)
print(have)
PY

got=""
VENV_SITE="$(ls -d "$ROOT"/models/.venv/lib/python3*/site-packages 2>/dev/null | head -n 1 || true)"
if [ -n "$VENV_SITE" ] && [ -f "$VENV_SITE/onnxruntime/capi/$LIB" ]; then
    if got="$("$PYTHON" "$TMP/extract.py" "$VENV_SITE" "$LIB" "$TMP/$LIB" "$PINNED")"; then
        echo "copied from $VENV_SITE (verified against its RECORD)"
    else
        echo "fetch_onnxruntime.sh: the copy in models/.venv did not verify; downloading" >&2
        got=""
    fi
fi
if [ -z "$got" ]; then
    if ! "$PYTHON" -m pip --version >/dev/null 2>&1; then
        echo "fetch_onnxruntime.sh: '$PYTHON -m pip' is not available; install pip (Debian: apt-get install python3-pip)" >&2
        exit 1
    fi
    echo "downloading onnxruntime==$VERSION from PyPI (pip download, about 24 MB)"
    "$PYTHON" -m pip download "onnxruntime==$VERSION" --no-deps --only-binary=:all: \
        --disable-pip-version-check -q -d "$TMP/wheel"
    WHEEL="$(ls "$TMP"/wheel/onnxruntime-"$VERSION"-*.whl | head -n 1)"
    got="$("$PYTHON" "$TMP/extract.py" "$WHEEL" "$LIB" "$TMP/$LIB" "$PINNED")"
fi

mkdir -p "$DEST_DIR"
mv -f "$TMP/$LIB" "$DEST"
chmod 0755 "$DEST"
echo "$got" >"$STAMP"
ln -sf "$LIB" "$DEST_DIR/$LINK"
echo "ONNX Runtime $VERSION: $DEST (sha256 $got)"
