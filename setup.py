"""Builds the optional compiled grid searches and transforms (the rest of the metadata: pyproject.toml)."""

import os

from setuptools import Extension, setup

# No fused multiply-adds (GCC contracts a * b + c by default on aarch64, e.g. a Raspberry Pi): the ray cast, the path
# lengths and the distance transform must round as numpy's and scipy's arithmetic does, step for step
# (tests/test_gridsearch.py and tests/test_grid_transforms.py compare them bit for bit)
FLAGS = [] if os.name == "nt" else ["-ffp-contract=off"]

setup(
    ext_modules=[
        Extension("mobika_server.planning._gridsearch", ["mobika_server/planning/_gridsearch.c"], optional=True,
                  depends=["mobika_server/_buffers.h"], extra_compile_args=FLAGS),
        Extension("mobika_server._grid_transforms", ["mobika_server/_grid_transforms.c"], optional=True,
                  depends=["mobika_server/_buffers.h"], extra_compile_args=FLAGS),
    ]
)
