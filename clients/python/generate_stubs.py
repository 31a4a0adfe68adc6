"""Regenerates the committed gRPC stubs in src/qpgesture_client/_proto/ from proto/ (needs the
`stubs` extra: grpcio-tools at the pinned version). Run from anywhere:
    python clients/python/generate_stubs.py [--check]
--check writes nothing and exits 1 when the committed stubs differ from freshly generated ones.
"""

import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
PROTO_DIR = HERE.parent.parent / "proto" / "qpgesture" / "v1"
OUT = HERE / "src"
PACKAGE = "qpgesture_client/_proto"
FILES = ("gesture_pb2.py", "gesture_pb2_grpc.py")


def generate(out: Path) -> None:
    from grpc_tools import protoc

    # A virtual proto path puts the generated modules inside this package, so the stubs import
    # each other as `qpgesture_client._proto.gesture_pb2`; the proto package stays qpgesture.v1.
    args = [
        "protoc",
        f"-I{PACKAGE}={PROTO_DIR}",
        f"--python_out={out}",
        f"--grpc_python_out={out}",
        f"{PACKAGE}/gesture.proto",
    ]
    if protoc.main(args) != 0:
        raise SystemExit("protoc failed")


def main() -> int:
    if "--check" in sys.argv:
        with tempfile.TemporaryDirectory() as tmp:
            generate(Path(tmp))
            stale = [
                f for f in FILES
                if (Path(tmp) / PACKAGE / f).read_bytes() != (OUT / PACKAGE / f).read_bytes()
            ]
        if stale:
            print(f"stale stubs (run {Path(__file__).name}): {', '.join(stale)}")
            return 1
        print("stubs match proto/")
        return 0
    generate(OUT)
    print(f"wrote {', '.join(FILES)} in {OUT / PACKAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
