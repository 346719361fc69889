"""The task model, its two file forms (explicit and geometric), and synthetic samples."""
