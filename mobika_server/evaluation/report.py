"""Prints evaluation results as an aligned table, and as one JSON line for machines."""

from __future__ import annotations

import json
from typing import Any


def table(rows: list[tuple[str, str, str]]) -> str:
    """Rows of (what, measured, target) as aligned text."""
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    lines = [f"{'':{w0}}  {'measured':{w1}}  target", "-" * (w0 + w1 + 12)]
    lines += [f"{a:{w0}}  {b:{w1}}  {c}" for a, b, c in rows]
    return "\n".join(lines)


def navigation_rows(r: dict[str, Any]) -> list[tuple[str, str, str]]:
    p, td, tn, pc, k = (r[k] for k in ("patrol", "table_with_depth", "table_without_depth", "person_in_corridor", "kidnap"))
    return [
        ("patrol: arrivals", f"{p['arrivals']}/{p['waypoints']}", "10/10"),
        ("patrol: collisions", str(p["collisions"]), "0"),
        ("patrol: simulated time", f"{p['sim_minutes']} min", ">= 10 min"),
        ("patrol: EKF RMS error", f"{p['ekf_rms_cm']} cm, {p['ekf_rms_deg']} deg", "<= 3 cm, <= 1 deg"),
        ("patrol: dead reckoning RMS error", f"{p['dead_reckoning_rms_cm']} cm, {p['dead_reckoning_rms_deg']} deg",
         f"(odometry bias {p['odometry_bias_left'] * 100:.0f} % left wheel)"),
        ("table, depth layer on: outcome", f"{td['state']}, {td['collisions']} collisions, under: {td['drove_under_table']}",
         "succeeded, 0, False"),
        ("table, depth layer off: outcome", f"{tn['state']}, {tn['collisions']} collisions", ">= 1 collision"),
        ("person in corridor: outcome", f"{pc['state']}, {pc['collisions']} collisions", "0 collisions"),
        ("person in corridor: min clearance", f"{pc['min_clearance_m']} m", "> 0 m"),
        ("kidnap: reported lost after", f"{k['reported_lost_after_s']} s", "a few s"),
        ("kidnap: task", f"{k['task_state']} ({k['task_reason']})", "failed (localization lost)"),
        ("kidnap: moved after lost", f"{k['moved_after_lost_m']} m", "0 m"),
        ("kidnap: relocalized by itself after", f"{k['relocalized_after_s']} s", "a few s"),
        ("kidnap: old task / new task", f"{k['old_task_state']} / {k['new_task_state']}", "failed / succeeded"),
        *localization_rows(r),
        ("wall-clock time of the evaluation", f"{r['wall_seconds']} s", ""),
    ]


def localization_rows(r: dict[str, Any]) -> list[tuple[str, str, str]]:
    k, lp, ll = r["kidnaps"], r["lying_person"], r["loaded_loop"]
    return [
        ("kidnaps: relocalized", f"{k['relocalized']}/{k['kidnaps']}", f"{k['kidnaps']}/{k['kidnaps']}"),
        ("kidnaps: time to relocalize p50 / max", f"{k['time_p50_s']} / {k['time_max_s']} s", "a few s"),
        ("kidnaps: false locks", str(k["false_locks"]), "0"),
        ("kidnaps: search wall time p50 / max", f"{k['search_wall_p50_s']} / {k['search_wall_max_s']} s",
         "(worker thread)"),
        ("lying person: tasks succeeded", f"{lp['succeeded']}/{lp['tasks']}", f"{lp['tasks']}/{lp['tasks']}"),
        ("lying person: 'lost' samples", f"{lp['lost_samples']} of {lp['samples']}", "0"),
        ("lying person: min inliers / consistency", f"{lp['min_inlier_fraction']} / {lp['min_consistency']}",
         "(inliers < 0.8 was 'lost' before)"),
        ("lying person: max error, collisions", f"{lp['max_error_cm']} cm, {lp['collisions']}", "<= 5 cm, 0"),
        (f"loaded loop x{ll['time_scale']:g}: tasks succeeded", f"{ll['succeeded']}/{ll['tasks']}",
         f"{ll['tasks']}/{ll['tasks']}"),
        (f"loaded loop x{ll['time_scale']:g}: 'lost' samples", str(ll["lost_samples"]), "0"),
        (f"loaded loop x{ll['time_scale']:g}: stalls, max stall", f"{ll['stalls']}, {ll['max_stall_ms']:.0f} ms",
         "up to 420 ms"),
    ]


def print_report(title: str, rows: list[tuple[str, str, str]], result: dict[str, Any], as_json: bool) -> None:
    print(title)
    print(table(rows))
    if as_json:
        print(json.dumps(result, separators=(",", ":")))
