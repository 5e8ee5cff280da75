"""The ``colony-abm`` command line: one module per subcommand, dispatched one way.

Every module has ``add_parser(sub)``, which adds its subcommand(s) with a
``handler`` (``args -> exit status``); :mod:`colony_abm.commands.main` builds the
parser from them and maps bad input to one line and exit status 2.
"""
