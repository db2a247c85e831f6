"""The data files of dynopt_lite (``*.json``: model parameters and benchmark definitions, SI).

The top-level ``data/`` folder is installed as the package ``dynopt_lite.data`` (see ``pyproject.toml``);
read the files through :func:`dynopt_lite.datafiles.load_data`.
"""
