"""Subcommands of the `synthglass` CLI.

Each module here defines `NAME`, `HELP`, `add_arguments(parser)` and `run(args) -> int`;
`synthglass.cli` discovers them, so adding a command is adding a module.
"""
