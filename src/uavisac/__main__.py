"""``python -m uavisac`` runs the command-line interface."""

from uavisac.cli.main import main

main()
