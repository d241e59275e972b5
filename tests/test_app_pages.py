"""An app's kiosk page through the API: set by the app itself (or staff) from an allowed origin, with German and
English titles and a data: icon; listed in the kiosk's home data; the kiosk gets a stream ticket as that app; the
kiosk's content security policy frames only the allowed origins."""

from __future__ import annotations

from typing import Any

from apiharness import Harness, run_app
from conftest import auth, write_sim_config

from mobika_server.config import load_config

ORIGIN = "http://127.0.0.1:8100"
PAGE = {"url": f"{ORIGIN}/mood/", "title": {"de": "Wie geht es Ihnen?", "en": "How are you?"},
        "icon": "data:image/png;base64,iVBORw0KGgo="}


def _bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def test_an_app_sets_its_page_the_kiosk_lists_it_and_gets_a_ticket_as_the_app(tmp_path):
    cfg = load_config(write_sim_config(tmp_path, extra=f'[apps]\npage_origins = ["{ORIGIN}"]\n'))

    async def scenario(h: Harness) -> dict[str, Any]:
        out: dict[str, Any] = {}
        mine = (await h.post("/api/v1/apps", {"name": "Mood check-in", "scopes": ["robot:read", "tablet:page"]})).json()
        other = (await h.post("/api/v1/apps", {"name": "Other", "scopes": ["robot:read", "tablet:page"]})).json()
        a_id, token = mine["app"]["id"], mine["token"]
        put = h.client.put
        mood = f"/api/v1/apps/{a_id}/page"
        out["ticket_before"] = (await h.post(f"/api/v1/tablet/apps/{a_id}/ticket", role="tablet")).status_code
        out["bad"] = [
            await put(mood, json={**PAGE, "url": "http://10.1.2.3:8100/x"}, headers=_bearer(token)),
            await put(mood, json={**PAGE, "icon": "javascript:alert(1)"}, headers=_bearer(token)),
            await put(f"/api/v1/apps/{a_id}/page", json={**PAGE, "title": {"de": "x"}}, headers=_bearer(token)),
            await put(f"/api/v1/apps/{a_id}/page", json=PAGE, headers=_bearer(other["token"])),
        ]
        out["set"] = await put(f"/api/v1/apps/{a_id}/page", json=PAGE, headers=_bearer(token))
        out["home"] = (await h.get("/api/v1/tablet/home", role="tablet")).json()["apps"]
        out["ticket"] = await h.post(f"/api/v1/tablet/apps/{a_id}/ticket", role="tablet")
        out["ticket_by_app"] = (await h.client.post(f"/api/v1/tablet/apps/{a_id}/ticket",
                                                    headers=_bearer(token))).status_code
        out["csp"] = (await h.client.get("/tablet/", headers=auth("tablet"))).headers["content-security-policy"]
        out["dashboard_csp"] = (await h.client.get("/dashboard/")).headers["content-security-policy"]
        out["entry"] = h.robot.tokens.redeem_ticket_entry(out["ticket"].json()["ticket"])
        out["deleted"] = (await h.client.delete(f"/api/v1/apps/{a_id}/page", headers=_bearer(token))).json()
        out["home_after"] = (await h.get("/api/v1/tablet/home", role="tablet")).json()["apps"]
        return out

    out = run_app(cfg, scenario)
    assert out["ticket_before"] == 404
    assert [r.status_code for r in out["bad"]] == [422, 422, 422, 403]
    fields = [r.json()["error"]["details"][0]["field"] for r in out["bad"][:3]]
    assert fields == ["url", "icon", "title.en"], [r.text for r in out["bad"]]
    assert "sets only its own page" in out["bad"][3].text
    assert out["set"].status_code == 200 and out["set"].json()["page"] == PAGE
    assert out["home"] == [{"id": out["set"].json()["id"], "name": "Mood check-in", **PAGE}]
    assert out["ticket"].status_code == 200 and out["ticket"].json()["scopes"] == ["robot:read", "tablet:page"]
    assert out["ticket_by_app"] == 403
    assert out["entry"].app == out["set"].json()["id"] and out["entry"].role.value == "app"
    assert out["csp"].endswith(f"frame-src {ORIGIN}") and "frame-src" not in out["dashboard_csp"]
    assert out["deleted"]["page"] is None and out["home_after"] == []
