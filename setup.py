"""Build hook for the optional compiled grid searches (mobika_server/planning/_gridsearch.c); the rest of the
project's metadata is in pyproject.toml. Without a C compiler the install goes on without them (optional=True)."""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension("mobika_server.planning._gridsearch", ["mobika_server/planning/_gridsearch.c"], optional=True)
    ]
)
