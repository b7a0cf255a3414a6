"""Subcommands of the `palmpick` CLI: each module has register(subparsers); its run(args) prints."""
