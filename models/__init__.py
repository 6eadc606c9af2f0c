"""The robot models, installed as the package ``ivs_drake.models`` (pyproject.toml maps it
onto this folder): ``ur5e.urdf``, found with ``importlib.resources`` by
:mod:`ivs_drake.drake.arm`."""
