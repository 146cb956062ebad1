"""Command-line interface (``uavisac``). Each sub-module registers its commands on ``app``."""
