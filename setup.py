"""The package list, beyond pyproject.toml (which holds everything else).

``graspctl._profiles`` is the top-level ``profiles/`` folder, mapped in pyproject.toml's
``[tool.setuptools.package-dir]``: the profiles stay where the project keeps them, next to
``graspctl/``, and a wheel carries them as ``graspctl/_profiles/{rigs,objects}/*.yaml``, where
``graspctl.profiles`` looks first (a source checkout or an editable install reads ``profiles/``).
pyproject.toml alone cannot list it: ``packages.find`` cannot be combined with a mapped package.
"""

from setuptools import find_namespace_packages, setup

setup(
    packages=[
        *find_namespace_packages(include=["graspctl", "graspctl.*"], exclude=["*.__pycache__"]),
        "graspctl._profiles",
        # The two YAML folders as packages of their own: listed only as data of their parent,
        # setuptools warns that they are absent from ``packages`` (and will stop installing them).
        "graspctl._profiles.rigs",
        "graspctl._profiles.objects",
    ],
)
