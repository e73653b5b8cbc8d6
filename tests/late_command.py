"""The tail of the interrupt tests' subprocess scripts: the script's ``run(args)`` as the CLI
command ``late`` (its module put in place, as the import of a command's module would), then
the console script's entry point on the script's own arguments.

A script defines ``run`` (and the names it needs) and ends with this text; it imports ``sys``,
``types`` and ``dmpmanifold.cli as cli``.
"""

RUN_AS_LATE_COMMAND = '''

def register(sub):
    parser = sub.add_parser("late")
    parser.set_defaults(func=run)
    return parser


sys.modules["dmpmanifold.cli.late"] = types.SimpleNamespace(register=register)
cli.SUBCOMMANDS += ("late",)
sys.argv = ["dmpmanifold", *sys.argv[1:]]
cli.console_main()
'''
