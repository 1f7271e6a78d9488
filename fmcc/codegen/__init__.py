"""Generate: derived system → the C sources, harness and build files."""
