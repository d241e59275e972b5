"""An independent client (schemathesis) over every operation of the real daemon: no 5xx that is not documented,
no undocumented status, content type or response shape."""

from __future__ import annotations

import pytest
import schemathesis
from conftest import TOKENS, write_sim_config
from daemon import Daemon
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from mobika_server.api.app import create_app
from mobika_server.config import load_config

# the document the daemon serves, built from the same kind of config (no server needed to collect the tests)
schema = schemathesis.openapi.from_dict(create_app(load_config()).openapi())
CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
]


@pytest.fixture(scope="module")
def daemon(tmp_path_factory):
    d = Daemon(write_sim_config(tmp_path_factory.mktemp("schemathesis")))
    yield d
    d.stop()


def test_the_schema_documents_every_api_operation():
    ops = [op for op in schema.get_all_operations()]
    paths = {op.ok().path for op in ops}
    assert {"/api/v1/stop", "/api/v1/teleop", "/api/v1/tasks", "/api/v1/persons"} <= paths
    for op in ops:
        responses = op.ok().definition.raw["responses"]
        assert {"401", "403", "404", "409", "413", "422", "503"} <= set(responses), op.ok().path


@schema.parametrize()
@settings(max_examples=6, derandomize=True, deadline=None, suppress_health_check=list(HealthCheck), database=None)
def test_every_operation_against_the_real_daemon(case, daemon):
    case.call_and_validate(
        base_url=daemon.base, headers={"Authorization": f"Bearer {TOKENS['operator']}"}, checks=CHECKS, timeout=10
    )
