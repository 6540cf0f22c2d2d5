"""One module per ``kickcap`` subcommand; each defines ``register(subparsers)``."""
