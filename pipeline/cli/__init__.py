"""The ``wheelchair-twin`` command line: one module per subcommand, wired by :mod:`.main`."""
