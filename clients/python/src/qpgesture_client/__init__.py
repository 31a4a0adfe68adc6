"""qpgesture-client: stream speech to a qpgesture server over gRPC, write BVH or GLB."""

from .bvh import quat_to_euler, to_bvh
from .client import Connection, Session, StreamFailed, stream_pcm, stream_wav
from .glb import read_glb_animation, to_glb
from .wav import Wav, read_wav
from .words import Word, read_words

__all__ = [
    "Connection",
    "Session",
    "StreamFailed",
    "Wav",
    "Word",
    "quat_to_euler",
    "read_glb_animation",
    "read_wav",
    "read_words",
    "stream_pcm",
    "stream_wav",
    "to_bvh",
    "to_glb",
]
