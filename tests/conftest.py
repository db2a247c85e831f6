"""Set-up shared by every test file (the sub-folders' conftest.py files add the fixtures of their subject).

Matplotlib draws with the non-interactive Agg backend, chosen here once before any test module imports
pyplot: the tests draw figures (the widget panels, the comparison report) but never show them, and a
machine without a display must run them. Lesson notebooks run in their own kernels and take the backend
from ``MPLBACKEND`` instead (``.ci/run`` sets it).
"""

import matplotlib

matplotlib.use("Agg")
