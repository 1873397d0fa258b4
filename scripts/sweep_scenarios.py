#!/usr/bin/env python3
"""Runs the shipped flight scenarios with random, valid changes of their rates, sensors, motors,
tuning, mismatch and base motion, one line per run: what was changed, computed-torque and PID-only
peak pointing error [deg], estimate error, final states and the first fault. A search for
settings where the loop misbehaves, not a benchmark.

    scripts/sweep_scenarios.py FIRST LAST OUTDIR [--gimbal PATH] [--float]

Seeds FIRST..LAST; each seed's scenario file and JSON are kept in OUTDIR. A file that gimbal sim
refuses is reported with its error (the draw asked for something the validation forbids).
"""
import argparse
import json
import math
import pathlib
import random
import subprocess
import sys
import tomllib

ROOT = pathlib.Path(__file__).resolve().parent.parent
FLIGHTS = ["hover", "manoeuvre", "steps", "lookdown_pan"]


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(type(v))


def write_toml(d, prefix=""):
    """The subset the scenarios use: scalars, arrays, tables and arrays of tables."""
    out = []
    scalars = {k: v for k, v in d.items() if not isinstance(v, dict) and not (
        isinstance(v, list) and v and isinstance(v[0], dict))}
    for k, v in scalars.items():
        out.append(f"{k} = {toml_value(v)}")
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.append(f"\n[{name}]")
            out.append(write_toml(v, name + "."))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                out.append(f"\n[[{name}]]")
                out.append(write_toml(item, name + "."))
    return "\n".join(x for x in out if x)


def draw(rng, s):
    """Changes scenario dict s in place; returns a short description."""
    desc = []
    t = lambda name: s.setdefault(name, {})

    control = rng.choice([250, 333, 400, 500, 500, 1000, 1000, 1000, 2000])
    plant = control * max(1, math.ceil(4000 / control))
    t("rates").update(control_hz=control, plant_hz=plant)
    desc.append(f"ctl {control}")

    imu = t("imu")
    imu_rate = rng.choice([control, control, 2 * control, 1000, 2000, 4000])
    imu["rate_hz"] = imu_rate
    lat = rng.choice([0.0, 0.0, 0.5, 1.0, 2.0, 3.0])
    imu["latency_ms"] = lat
    if rng.random() < 0.3:
        imu["gyro_noise_density_dps"] = rng.choice([0.0014, 0.0028, 0.007, 0.014])
        desc.append(f"gyro {imu['gyro_noise_density_dps']}")
    desc.append(f"imu {imu_rate}Hz+{lat}ms")

    ctl = t("controller")
    fmax = control / 10
    fn = rng.choice([10, 15, 20, 30, 30, 40, 60, 80])
    fn = min(fn, fmax)
    zeta = rng.choice([0.5, 0.7, 0.8, 0.8, 1.0, 1.3])
    fp = min(rng.choice([1, 2, 4, 6, 6, 10]), fn / 2)
    ctl.update(rate_natural_frequency_hz=fn, rate_damping=zeta, pose_bandwidth_hz=fp)
    desc.append(f"fn {fn:g}/{zeta:g} fp {fp:g}")
    # Long enough for the latency, the gap between samples and one tick.
    need = lat / 1000 + 1 / imu_rate + 1 / control
    ctl["imu_timeout"] = max(0.005, round(2 * need + 0.002, 4))

    motor = t("motor")
    bw = rng.choice([0, 200, 400, 1000, 1000])
    motor["bandwidth_hz"] = bw
    if rng.random() < 0.4:
        motor["viscous"] = rng.choice([0.0, 0.002, 0.01])
        motor["coulomb"] = rng.choice([0.0, 0.005, 0.02])
        motor["cogging"] = rng.choice([0.0, 0.002, 0.01])
        desc.append(f"fric {motor['viscous']}/{motor['coulomb']}/{motor['cogging']}")
    desc.append(f"motor {bw}Hz")

    enc = t("encoder")
    enc["counts_per_rev"] = rng.choice([0, 4096, 8192, 16384, 16384, 65536])
    desc.append(f"enc {enc['counts_per_rev']}")

    mm = t("mismatch")
    mm["inertia"] = rng.choice([0.0, 0.2, 0.2, 0.4])
    if rng.random() < 0.3:
        mm["mass"] = rng.choice([0.05, 0.1])
        mm["com_offset"] = rng.choice([0.001, 0.003])
        desc.append(f"mass {mm['mass']} com {mm['com_offset']}")
    desc.append(f"mism {mm['inertia']}")

    base = t("base")
    vib = base.setdefault("vibration", {})
    k = rng.choice([0.0, 0.5, 1.0, 1.0, 2.0, 3.0])
    vib["angular_rms_dps"] = [round(k * x, 3) for x in vib.get("angular_rms_dps", [1.5, 1.5, 0.8])]
    vib["linear_rms"] = [round(k * x, 3) for x in vib.get("linear_rms", [1.0, 1.0, 2.0])]
    lo = rng.choice([20, 50, 80, 120])
    vib["band_hz"] = [lo, min(lo * rng.choice([1.5, 2.5]), imu_rate / 2 * 0.95)]
    if vib["band_hz"][1] <= lo:
        vib["band_hz"] = [lo * 0.5, lo * 0.9]
    desc.append(f"vib x{k:g} {vib['band_hz'][0]:g}-{vib['band_hz'][1]:g}Hz")

    if rng.random() < 0.4:
        s.pop("autopilot", None)
        desc.append("unaided")
    s["seed"] = rng.randrange(1, 1000)
    return ", ".join(desc)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("first", type=int)
    ap.add_argument("last", type=int)
    ap.add_argument("outdir", type=pathlib.Path)
    ap.add_argument("--gimbal", default=str(ROOT / "build/release/sim/cli/gimbal"))
    ap.add_argument("--float", action="store_true")
    a = ap.parse_args()
    a.outdir.mkdir(parents=True, exist_ok=True)
    for i in range(a.first, a.last + 1):
        rng = random.Random(i)
        name = rng.choice(FLIGHTS)
        src = ROOT / "sim/scenarios" / f"{name}.toml"
        s = tomllib.loads(src.read_text())
        s["model"] = str((src.parent / s["model"]).resolve())
        s.pop("expect", None)
        desc = draw(rng, s)
        f = a.outdir / f"{i:04d}_{name}.toml"
        f.write_text(write_toml(s) + "\n")
        cmd = [a.gimbal, "sim", "--scenario", str(f), "--compare", "--json", "--no-progress"]
        if a.float:
            cmd.append("--float")
        r = subprocess.run(cmd, capture_output=True, text=True)
        (a.outdir / f"{i:04d}_{name}.json").write_text(r.stdout)
        try:
            d = json.loads(r.stdout)
        except ValueError:
            print(f"{i:4d} {name:12s} exit {r.returncode}: {r.stderr.strip()[:200]} | {desc}", flush=True)
            continue

        def fault(x):
            e = [v for v in x["supervisor_events"] if v["reason"] != "none"]
            return f"{e[0]['reason']}@{e[0]['t_s']:.2f}" if e else "-"

        ct, pid = d["computed_torque"], d["pid_only"]
        print(f"{i:4d} {name:12s} CT {ct['pointing_error_deg']['max']:8.4f} est {ct['estimate_error_deg']['max']:7.4f} "
              f"{ct['final_state']:6s} {fault(ct):18s} PID {pid['pointing_error_deg']['max']:8.4f} "
              f"{pid['final_state']:6s} {fault(pid):18s} | {desc}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
