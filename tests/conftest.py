"""Test configuration: property-based tests are derandomized under CI (reproducible runs), and
Hypothesis keeps no example database (it would replay earlier failures, so a run would depend
on the runs before it) and writes its other files (constants, unicode data) into a temporary
folder removed at exit, not ``.hypothesis/`` in the checkout."""

import atexit
import os
import shutil
import tempfile

if not os.environ.get("HYPOTHESIS_STORAGE_DIRECTORY"):  # read by Hypothesis on first use
    _storage = tempfile.mkdtemp(prefix="sa_arm_hypothesis_")
    os.environ["HYPOTHESIS_STORAGE_DIRECTORY"] = _storage
    atexit.register(shutil.rmtree, _storage, ignore_errors=True)

from hypothesis import settings

settings.register_profile("local", database=None)
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True, database=None)
settings.load_profile("ci" if os.environ.get("CI") else "local")
