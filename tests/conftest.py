"""Test configuration: hypothesis runs derandomized (the same examples on every run, so that
CI is reproducible); ``HYPOTHESIS_PROFILE=explore`` draws fresh random examples."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
