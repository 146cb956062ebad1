"""``python -m uavisac`` runs the command-line interface."""

from uavisac.cli.main import main

if __name__ == "__main__":  # importing the module (e.g. to document it) runs nothing
    main()
