"""Subcommands of the `palmpick` CLI (listed in palmpick.cli.COMMANDS): each module has add_arguments(parser),
which imports nothing heavy, and run(args), which prints; only the module of the command being run is imported."""
