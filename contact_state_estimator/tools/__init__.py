"""Command-line tools: thin ``main(argv) -> int`` wrappers over testable functions."""
