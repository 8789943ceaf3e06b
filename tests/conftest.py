"""Test configuration: property-based tests are derandomized under CI (reproducible runs), and
Hypothesis keeps no example database (it would write ``.hypothesis/`` into the checkout and
replay earlier failures, so a run would depend on the runs before it)."""

import os

from hypothesis import settings

settings.register_profile("local", database=None)
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True, database=None)
settings.load_profile("ci" if os.environ.get("CI") else "local")
