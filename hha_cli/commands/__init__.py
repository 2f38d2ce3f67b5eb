"""The ``hha`` subcommands, one module per topic, each with ``register(subparsers)``.

Each module imports only the standard library and :mod:`hha_cli.args` at import time and
loads the heavy packages in its handlers, so ``hha --help`` stays fast.
"""
