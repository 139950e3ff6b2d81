"""One module per ``ejgym`` subcommand; each exposes ``register(subparsers)``."""
