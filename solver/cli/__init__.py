"""`exo` subcommands of the solver package (model, hybrid, solve)."""
