//! File formats (placeholder until the I/O layer lands).
