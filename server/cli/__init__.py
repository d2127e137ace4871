"""The `exo` command line: one root parser, subcommands contributed by each package."""
