"""`pedcli convert dut SRC --out LOGS`: public datasets -> CSV sessions of the log contract."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from pedcli.cli import options
from pedcli.cli.app import app
from pedcli.cli.common import console, progress_bar, render_table
from pedcli.cli.jsonout import emit_json

convert_app = typer.Typer(
    name="convert", no_args_is_help=True, add_completion=False,
    help="Convert public pedestrian datasets into CSV sessions of the log contract.",
)
app.add_typer(convert_app, name="convert")


@convert_app.command("dut")
def dut_cmd(
    src: Path = typer.Argument(..., help="Folder with the DUT clips (intersection_NN_* files)."),
    out: Path = options.out("Folder for the CSV sessions (one per clip)."),
    keep_parked: bool = typer.Option(False, "--keep-parked",
                                     help="Keep parked cars in vehicles.csv (default: left "
                                          "out, listed in convert_report.json)."),
    keep_cross_street: bool = typer.Option(
        False, "--keep-cross-street", help="Keep cars that never drive through the crosswalk "
        "(the intersection's cross street; default: left out, listed in convert_report.json)."),
    overlays: bool = typer.Option(False, "--overlays",
                                  help="Also draw OUT/overlays/dut-NN.png: trajectories and "
                                       "the measured geometry on each background image."),
    as_json: bool = options.as_json(),
    geometry: Path | None = typer.Option(
        None, "--geometry", help="YAML file of per-clip geometry (dut-NN: origin_xy_m, "
        "road_width_m, crosswalk_width_m[, road_heading_rad]) replacing the measurement "
        "(docs/dut.md)."),
    skip_bad_clips: bool = typer.Option(
        False, "--skip-bad-clips", help="Leave out a clip that cannot be converted and list "
        "it with its reason (default: the first such clip is an error)."),
    quiet: bool = options.quiet("No progress bar or summary table."),
) -> None:
    """DUT crosswalk drone clips -> one CSV session per clip, geometry found per clip."""
    from pedcli.convert.dut import convert_dut, find_clips
    from pedcli.io.outdir import check_out

    check_out(out, "convert dut", inputs=[src])  # before find_clips reads the folder
    n = len(find_clips(src, [] if skip_bad_clips else None))
    with progress_bar(quiet) as prog:
        task = prog.add_task("convert dut", total=n)
        result = convert_dut(src, out, keep_parked=keep_parked,
                             keep_cross_street=keep_cross_street, overlays=overlays,
                             geometry=geometry, skip_bad_clips=skip_bad_clips,
                             on_done=lambda _sid: prog.advance(task))
    if as_json:
        emit_json("convert dut", result.out_dir, {"clips": result.clips,
                                                  "skipped_clips": result.skipped})
        return
    for s in result.skipped:
        console.print(f"skipped {s['session_id']}: {s['reason']}")
    if quiet:
        return
    rows = []
    for c in result.clips:
        g, chk = c["geometry"], c["geometry_check"]["crossing_points"]
        ox, oy = g["origin_xy_m"]
        rows.append([c["session_id"], c["pedestrians"], c["vehicles_written"],
                     len(c["parked_vehicles"]) + len(c["cross_street_vehicles"]),
                     c["duration_s"], f"{ox:.2f},{oy:.2f}",
                     g["road_width_m"], g["crosswalk_width_m"],
                     chk.get("share_within_1m_of_band", float("nan"))])
    render_table(
        "DUT clips converted", ["session", "peds", "vehicles", "left_out", "dur_s", "origin_m",
                                "road_m", "cw_m", "in_cw"],
        rows,
        caption="Geometry per clip from its background image and trajectories (docs/dut.md; "
                "how: convert_report.json geometry_source). in_cw: "
                "share of the pedestrians crossing the road centre line within 1 m of the "
                "crosswalk band. t_s = frame / 23.98; no gaze; left out: parked and "
                "cross-street cars (unless kept).")
    console.print(f"wrote {len(rows)} sessions and convert_report.json to {out}")


@convert_app.command("tracks")
def tracks_cmd(
    spec: Path = typer.Argument(..., help="YAML spec of the dataset: files, columns, agents, "
                                          "units, scene (docs/convert-tracks.md)."),
    out: Path = options.out("Folder for the CSV sessions."),
    as_json: bool = options.as_json(),
    quiet: bool = options.quiet("No summary table."),
) -> None:
    """A CSV trajectory dataset (any top view) -> CSV sessions of the log contract."""
    from pedcli.convert.tracks import convert_tracks

    report = convert_tracks(spec, out)
    if as_json:
        emit_json("convert tracks", out, {"sessions": report["sessions"]})
        return
    if quiet:
        return
    rows = [[s["session_id"], s["pedestrians"], s["pedestrian_samples"], s["vehicles"],
             s["vehicle_samples"], s["scene_source"]] for s in report["sessions"]]
    render_table("Sessions converted", ["session", "peds", "ped_samples", "vehicles",
                                        "veh_samples", "scene"], rows,
                 caption=f"From {spec}; positions x unit_scale = metres (docs/convert-tracks.md).")
    console.print(f"wrote {len(rows)} sessions and convert_report.json to {out}")


BREAKDOWN_COLUMNS = ["horizon_s", "ade_cv", "ade_hybrid", "ade_diff_%", "fde_cv", "fde_hybrid",
                     "rmse_cv", "rmse_hybrid", "n"]


def _breakdown_rows(by_horizon: list[dict[str, Any]]) -> list[list[Any]]:
    """The printed rows of a breakdown's ``by_horizon`` block (errors in m)."""
    def pct(v: float) -> str:  # "0.0", not "-0.0", for a difference that rounds to none
        return f"{v:+.1f}" if round(v, 1) != 0 else "0.0"

    return [[f"{r['horizon_s']:g}", r["ade_cv_m"], r["ade_hybrid_m"], pct(r["ade_diff_pct"]),
             r["fde_cv_m"], r["fde_hybrid_m"], r["rmse_cv_m"], r["rmse_hybrid_m"], r["n"]]
            for r in by_horizon]


@convert_app.command("dut-breakdown")
def dut_breakdown_cmd(
    results: Path = typer.Argument(..., help="The work folder of pipelines/dut.yaml (logs/, "
                                             "features/, predictions/, evaluation/)."),
    out: Path = options.out("Folder for dut_breakdown.{json,csv,md}."),
    tuning_clips: str = typer.Option(
        "", "--tuning-clips", help="Comma-separated sessions used to choose a parameter "
        "(e.g. dut-01,dut-02): the comparison is also given on the other clips alone."),
    as_json: bool = options.as_json(),
    quiet: bool = options.quiet("No summary table."),
) -> None:
    """Hybrid vs constant velocity on the DUT clips: by horizon, origin state, transition."""
    from pedcli.convert.dut_analysis import tuning_phrase, write_breakdown

    tuning = [c.strip() for c in tuning_clips.split(",") if c.strip()]
    b = write_breakdown(results, out, tuning or None)
    if as_json:
        emit_json("convert dut-breakdown", out, b)
        return
    if quiet:
        return
    p = b.get("evaluation_protocol", {})
    g = b.get("gap_model", {})
    render_table(
        "DUT real-world clips: hybrid vs constant velocity", BREAKDOWN_COLUMNS,
        _breakdown_rows(b.get("by_horizon", [])),
        caption=f"Protocol: dt {p.get('dt_s')} s, history >= {p.get('history_s')} s, "
                f"{p.get('n_origins')} origins with the whole horizon measured, most likely "
                f"future; metres. Gap model asked {g.get('gap_evaluations')} times in "
                f"{g.get('futures')} futures, accepted {g.get('accepted_futures')}.")
    held = b.get("held_out")
    if held:
        render_table(
            "DUT held-out clips: hybrid vs constant velocity", BREAKDOWN_COLUMNS,
            _breakdown_rows(held["by_horizon"]),
            caption=f"Clips {', '.join(held['sessions'])} only "
                    f"({tuning_phrase(held['tuning_sessions'])}); same protocol as above.")
    console.print(f"goal (no worse at 3 s, better beyond): "
                  f"{'met' if b.get('goal', {}).get('met') else 'not met'} on all clips"
                  + (f", {'met' if held['goal']['met'] else 'not met'} on the held-out clips"
                     if held else "") + f"; wrote {out}")
