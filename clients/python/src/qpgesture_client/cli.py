"""`qpgesture-client`: stream a WAV (real-time paced or as fast as allowed) or the microphone to
a qpgesture server and write the gestures as BVH or GLB (by the output's extension)."""

from __future__ import annotations

import argparse
import os
import queue
import sys
from pathlib import Path

from .bvh import to_bvh
from .client import Connection, Session, StreamFailed, stream_pcm, stream_wav
from .glb import to_glb
from .wav import read_wav
from .words import read_words


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="qpgesture-client", description=__doc__)
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--wav", type=Path, help="a WAV file to stream")
    source.add_argument("--mic", action="store_true", help="the microphone (needs the [mic] extra)")
    p.add_argument("--words", type=Path, help="the WAV's transcript (.TextGrid, .tsv or .json)")
    p.add_argument("--seconds", type=float, default=10.0, help="how long to record with --mic [10]")
    p.add_argument("--server", default="localhost:50051", help="the gRPC server [localhost:50051]")
    p.add_argument("--database", default="", help="a database by name [the server's default]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--target", default="", help="retarget to a rig: vrm, mixamo, ue5, smplx or one the server has")
    p.add_argument("--realtime", action="store_true", help="pace the WAV at real time")
    p.add_argument("--out", type=Path, required=True, help="OUT.bvh or OUT.glb")
    p.add_argument("--quiet", action="store_true", help="no line per step")
    p.add_argument("--api-key", default=os.environ.get("QPGESTURE_API_KEY") or None,
                   help="the server's API key [env QPGESTURE_API_KEY, safer: a flag shows in the process list]")
    p.add_argument("--tls", action="store_true", help="connect with TLS (the system's CAs unless --tls-ca)")
    p.add_argument("--tls-ca", type=Path, help="the CA certificate (PEM) to trust; implies --tls")
    p.add_argument("--tls-client-cert", type=Path, help="a client certificate chain (PEM) for mutual TLS")
    p.add_argument("--tls-client-key", type=Path, help="its private key (PEM)")
    return p


def _connection(args) -> Connection:
    if bool(args.tls_client_cert) != bool(args.tls_client_key):
        raise ValueError("--tls-client-cert and --tls-client-key go together")
    read = lambda path: path.read_bytes() if path else None  # noqa: E731
    return Connection(api_key=args.api_key, tls=args.tls, root_certificates=read(args.tls_ca),
                      client_key=read(args.tls_client_key), client_chain=read(args.tls_client_cert))


def _microphone(seconds: float):
    try:
        import sounddevice
    except ImportError:
        raise SystemExit("--mic needs sounddevice: pip install 'qpgesture-client[mic]'") from None
    blocks: queue.Queue[bytes] = queue.Queue(maxsize=64)
    frames = int(seconds * 16000)

    def chunks():
        with sounddevice.RawInputStream(samplerate=16000, channels=1, dtype="int16", blocksize=1600,
                                        callback=lambda data, *_: blocks.put(bytes(data))):
            got = 0
            while got < frames:
                block = blocks.get()
                got += len(block) // 2
                yield block

    return chunks()


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.out.suffix.lower() not in (".bvh", ".glb"):
        print(f"qpgesture-client: {args.out}: the output must end in .bvh or .glb", file=sys.stderr)
        return 2
    options = {"database": args.database, "seed": args.seed, "target": args.target}
    try:
        options["connection"] = _connection(args)
        if args.wav:
            words = read_words(args.words) if args.words else []
            responses = stream_wav(args.server, read_wav(args.wav), words=words, realtime=args.realtime, **options)
        else:
            responses = stream_pcm(args.server, _microphone(args.seconds), sample_rate=16000, **options)
        session = Session()
        for response in responses:
            kind = session.add(response)
            if kind == "step" and not args.quiet:
                s = response.step
                words_ = f' "{s.context}"' if s.context else ""
                print(f"step {s.index}: codes {' '.join(map(str, s.codes))} ({s.modality}){words_}", file=sys.stderr)
        frames = session.frame_list()
        data = to_glb(session.header, frames) if args.out.suffix.lower() == ".glb" else to_bvh(session.header, frames).encode()
        args.out.write_bytes(data)
    except (StreamFailed, ValueError, OSError) as e:
        print(f"qpgesture-client: {e}", file=sys.stderr)
        return 1
    print(f"{len(session.steps)} steps, {len(frames)} frames -> {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
