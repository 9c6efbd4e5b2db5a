"""A/B of PX4 SITL delegate-mode landings on a stationary pad: named variants of mission
overrides, flown interleaved (flight 0 of every variant, then flight 1, ...), one boot each.

    PX4_SITL=../shared/sitl/px4 python bench/px4_delegate_ab.py --flights 8 --out runs/px4-ab \\
        base: \\
        'xyp:controller.delegate.autopilot_params={"MPC_XY_TRAJ_P":1,"MPC_JERK_AUTO":8,"MPC_XY_P":1.8};controller.delegate.lead_s=0.55'

A variant is ``NAME:KEY=JSON;KEY=JSON`` (dotted mission keys, as ``lander.sim.sitl.fly`` takes
them), on top of the head-to-head's stationary scenario; ``NAME+lte:...`` also starts PX4's
``landing_target_estimator`` after boot (the irlock path that ``frame: angles`` needs; the SIH
airframe does not start it); ``NAME+gnss:...`` replaces SIH's GNSS receiver, before lander starts,
with one that reports its own accuracy (``bench/honest_gnss.py``; ``gnss.pos_sd_m=0.02`` and the
like set its noise).  ``boot.PARAM=VALUE`` sets a PX4 parameter at boot.  Besides the touchdown,
each flight's MCAP gives the horizontal offset by truth between vehicle and pad while PX4 descends
2.0-0.4 m over it (RMS): a touchdown is one draw from that, so it tells variants apart in fewer
flights.  About 50 s a flight; a re-run skips what OUT/flights.jsonl already holds, and ``--table``
prints it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from honest_gnss import BOOT_PARAMS, HonestGnss, replace_sih_receiver

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions/px4-sitl-virtual-camera.yaml"
BASE: dict[str, object] = {
    "sim.ugv.path": "stationary",
    "sim.ugv.start_ned_m": [2.0, 1.0],
    "controller.mode": "delegate",
    "fsm.mission_timeout_s": 90.0,
}


def parse_variant(text: str) -> tuple[str, set[str], dict[str, object]]:
    """``NAME[+lte][+gnss]:KEY=JSON;...`` → (name, its options, overrides)."""
    name, _, rest = text.partition(":")
    options = set(name.split("+")[1:])
    if options - {"lte", "gnss"}:
        raise SystemExit(f"{text!r}: unknown option(s) {sorted(options - {'lte', 'gnss'})}")
    overrides: dict[str, object] = {}
    for item in filter(None, rest.split(";")):
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"{text!r}: {item!r} is not KEY=JSON")
        try:
            overrides[key.strip()] = json.loads(value)
        except json.JSONDecodeError as exc:
            raise SystemExit(f"{text!r}: {key} is not JSON ({exc})") from exc
    return name, options, overrides


def split_overrides(
    overrides: dict[str, object],
) -> tuple[dict[str, object], dict[str, float], dict[str, float]]:
    """(mission keys, PX4's parameters at boot, the receiver's settings)."""
    mission = {k: v for k, v in overrides.items() if not k.startswith(("boot.", "gnss."))}
    boot = {k[5:]: float(v) for k, v in overrides.items() if k.startswith("boot.")}  # type: ignore[arg-type]
    gnss = {k[5:]: float(v) for k, v in overrides.items() if k.startswith("gnss.")}  # type: ignore[arg-type]
    return mission, boot, gnss


def descent_offset_rms_m(record: Path, low_m: float = 0.4, high_m: float = 2.0) -> float | None:
    """The vehicle's horizontal offset from the pad by truth while delegated between ``low_m``
    and ``high_m`` over it, RMS; None without such ticks."""
    from lander.record.reader import read_log

    log = read_log(record)
    # the recorder writes a truth sample beside each tick, at the tick's log time
    tick_at = {m[0]: m[2] for m in log.messages["/tick"]}
    pad_at = {m[0]: m[2] for m in log.messages["/truth/ugv"]}
    offsets = []
    for log_time, uav in ((m[0], m[2]) for m in log.messages["/truth/uav"]):
        tick, pad = tick_at.get(log_time), pad_at.get(log_time)
        if tick is None or pad is None or tick["phase"] != "delegated":
            continue
        p, q = uav["pose"]["position"], pad["pose"]["position"]
        if low_m < q["z"] - p["z"] < high_m:
            offsets.append(np.hypot(q["x"] - p["x"], q["y"] - p["y"]))
    return float(np.sqrt(np.mean(np.square(offsets)))) if offsets else None


def table(done: list[dict[str, Any]]) -> str:
    lines = [
        "| variant | flights | landed | within 0.10 m | error p50 / p95 (m) | descent offset RMS, mean (m) "
        "| time p50 |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in dict.fromkeys(d["variant"] for d in done):
        runs = [d for d in done if d["variant"] == name]
        errors = [d["touchdown_error_m"] for d in runs if d.get("touchdown_error_m") is not None]
        rms = [d["descent_offset_rms_m"] for d in runs if d.get("descent_offset_rms_m") is not None]
        times = [d["time_to_land_s"] for d in runs if d.get("outcome") == "landed"]
        landed = sum(d.get("outcome") == "landed" for d in runs)
        within = sum(e <= 0.10 for e in errors)
        err = f"{np.percentile(errors, 50):.3f} / {np.percentile(errors, 95):.3f}" if errors else "–"
        lines.append(
            f"| {name} | {len(runs)} | {landed} | {within} | {err} | "
            f"{np.mean(rms):.3f} | {np.median(times) if times else float('nan'):.1f} s |"
        )
    return "\n".join(lines)


def main() -> int:
    from lander.sim.sitl import SitlAutopilot, SitlError, fly, locate

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "variants", nargs="*", help="NAME[+lte][+gnss]:KEY=JSON;KEY=JSON (NAME: alone is the mission)"
    )
    ap.add_argument("--flights", type=int, default=8, help="flights per variant (default 8)")
    ap.add_argument("--out", type=Path, default=ROOT / "runs/px4-delegate-ab")
    ap.add_argument("--table", action="store_true", help="print the table of what is there, fly nothing")
    ap.add_argument(
        "--mission",
        type=Path,
        default=MISSION,
        help="the mission the variants change (default px4-sitl-virtual-camera, with the stationary pad)",
    )
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    store = args.out / "flights.jsonl"
    done = [json.loads(ln) for ln in store.read_text().splitlines() if ln.strip()] if store.exists() else []
    if args.table:
        print(table(done))
        return 0
    variants = [parse_variant(v) for v in args.variants]
    have = {(d["variant"], d["flight"]) for d in done}
    try:
        install = locate("px4")
    except SitlError as exc:
        print(f"px4_delegate_ab: {exc}", file=sys.stderr)
        return 2
    started: dict[Path, str] = {}

    def start_estimator(autopilot: SitlAutopilot, _log: Path) -> None:
        try:
            started[autopilot.root] = autopilot.px4_command("landing_target_estimator", "start") or "started"
        except SitlError as exc:
            started[autopilot.root] = f"FAILED: {exc}"

    receivers: list[HonestGnss] = []

    for i in range(args.flights):
        for name, options, overrides in variants:
            if (name, i) in have:
                continue
            lte, honest = "lte" in options, "gnss" in options
            mission, boot, receiver_settings = split_overrides(overrides)
            out_dir = args.out / name / f"{i:02d}"

            def feed(
                autopilot: SitlAutopilot, seed: int = i, settings: dict[str, float] = receiver_settings
            ) -> None:
                receivers.append(replace_sih_receiver(autopilot, seed=seed, **settings))

            try:
                summary = fly(
                    install,
                    args.mission,
                    out_dir,
                    {**BASE, **mission},
                    during=start_estimator if lte else None,
                    params={**(BOOT_PARAMS if honest else {}), **boot} or None,
                    before=feed if honest else None,
                )
            except RuntimeError as exc:
                summary = {"outcome": f"not flown: {exc}"}
            receiver = None
            if receivers:  # the one feed() started for this flight
                gnss = receivers.pop()
                gnss.stop()
                receiver = {"sent": gnss.sent, "error": gnss.error, "sysid": gnss.sysid}
            record = out_dir / "flight.mcap"
            result = {
                "variant": name,
                "flight": i,
                "outcome": summary.get("outcome"),
                "touchdown_error_m": summary.get("touchdown_error_m"),
                "time_to_land_s": summary.get("time_to_land_s"),
                "descent_offset_rms_m": descent_offset_rms_m(record) if record.exists() else None,
                "overrides": overrides,
                "estimator_start": started.get((out_dir / "sitl").resolve()) if lte else None,
                "receiver": receiver,
            }
            done.append(result)
            with store.open("a") as f:
                f.write(json.dumps(result) + "\n")
            print(json.dumps(result), flush=True)
    print(table(done))
    return 0


if __name__ == "__main__":
    sys.exit(main())
