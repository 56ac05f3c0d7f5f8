//! The scene file (pending).
