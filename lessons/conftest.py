"""Lessons under pytest (nbval) run in fast mode unless full mode is asked for.

A notebook's kernel inherits this process's environment, and :mod:`dynopt_lite.course` reads
``DYNOPT_LITE_FAST`` there: ``"1"`` shrinks every sweep to what the lesson's asserts need. Under pytest
it is ``"1"`` unless the caller set it, so the README's test command checks every lesson in minutes;
``DYNOPT_LITE_FAST=0 python -m pytest lessons`` runs them in full mode, as a student's Jupyter does
(there the variable is unset), and CI runs that as a step of its own.
"""

import os

os.environ.setdefault("DYNOPT_LITE_FAST", "1")
