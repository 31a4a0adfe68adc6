//! Takes, transcripts, audio, the synthetic speaker and training-tensor export.
