"""Command line: argument parsing only; each subcommand calls one function of the package."""
