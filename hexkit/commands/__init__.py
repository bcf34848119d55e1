"""One module per ``hexkit`` subcommand: ``add_parser(subparsers)`` registers it and sets
``run(args) -> int`` as the handler (``parser.set_defaults(run=run)``). Heavy imports go inside
``run`` so that ``hexkit --help`` stays fast."""
