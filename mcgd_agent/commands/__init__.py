"""The ``mcgd`` command: its entry point and the agent package's subcommands (train, eval, plot)."""
