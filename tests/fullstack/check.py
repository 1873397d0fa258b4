#!/usr/bin/env python3
"""The full-stack vcan test's verdict (run_fullstack.sh writes the JSON files into WORKDIR).

Lockstep (the default; the summaries have a "lockstep" object):
clean run: the emulator's plant-truth pointing error (camera vs the orientation held when
scoring starts) equals the in-process CAN SIL's (can.hold_error_deg) within LOCKSTEP_TOL (the
two runs are the same computation in the same order; only the frames' receive stamps differ),
every emulated period was one firmware tick, no frame was dropped.
flood run (when its files exist): one tick per period again, the peak error within the bound,
and the rejects of the flood counted (firmware: unrouted; emulator: unclaimed). cangen's random
frames can hit a configured ID (a MIT reply with random data), so no equality there.
Real time (FULLSTACK_REALTIME=1): the tolerances below, and ticks within 1 % of duration x rate.
"""
import json
import os
import sys

# Tolerances [deg], from the measurements in docs/performance.md ("Full-stack SIL over CAN"):
RMS_TOL = 0.010   # |rms(vcan) - rms(in-process)|
MAX_TOL = 0.030   # |max(vcan) - max(in-process)|
# hover_short.toml expect.peak_error_deg, clean and flooded (in-process: 0.09); FULLSTACK_PEAK_BOUND
# overrides it for a configuration with a slower IMU.
PEAK_BOUND = float(os.environ.get("FULLSTACK_PEAK_BOUND", "0.2"))
RATE_TOL = 0.01   # ticks within 1 % of duration x rate
LOCKSTEP_TOL = 1e-6  # [deg] lockstep vs in-process, rms and max


def load(work, name):
    with open(os.path.join(work, name)) as f:
        return json.load(f)


def find(obj, key):
    """The first value named key anywhere in obj (gimbal-fw's summary layout is its own)."""
    if isinstance(obj, dict):
        if key in obj:
            return obj[key]
        for v in obj.values():
            r = find(v, key)
            if r is not None:
                return r
    elif isinstance(obj, list):
        for v in obj:
            r = find(v, key)
            if r is not None:
                return r
    return None


def main():
    work = sys.argv[1]
    failures = []
    ref = load(work, "reference.json")["can"]["hold_error_deg"]
    print("in-process CAN SIL  hold error rms %.5f  p99 %.5f  max %.5f deg" % (ref["rms"], ref["p99"], ref["max"]))
    for tag in ("clean", "flood"):
        if not os.path.exists(os.path.join(work, "emulate_%s.json" % tag)):
            continue
        emu = load(work, "emulate_%s.json" % tag)
        fw = load(work, "firmware_%s.json" % tag)
        e = emu["hold_error_deg"]
        print("%-5s vcan run      hold error rms %.5f  p99 %.5f  max %.5f deg over %d samples" %
              (tag, e["rms"], e["p99"], e["max"], emu["scored_samples"]))
        ticks, rate, dur = find(fw, "ticks"), find(fw, "control_rate_hz") or find(fw, "rate_hz"), find(fw, "duration_s")
        lockstep = "lockstep" in emu
        if lockstep:
            el, fl = emu["lockstep"], fw.get("lockstep", {})
            print("      lockstep: %d periods, firmware %s ticks (%s s simulated, %.2f s wall, stopped by %s); "
                  "syncs resent %d, repeated %s; frames dropped %d / %s" %
                  (el["periods"], ticks, fl.get("simulated_s"), emu["wall_s"], fw.get("stopped_by"),
                   el["resent_syncs"], fl.get("repeated_syncs"), el["frames_dropped"], fl.get("frames_dropped")))
            if ticks != el["periods"]:
                failures.append("%s: %s firmware ticks for %d emulated periods" % (tag, ticks, el["periods"]))
            if el["frames_dropped"] != 0 or fl.get("frames_dropped", 0) != 0:
                failures.append("%s: lockstep hold overflowed (frames dropped)" % tag)
            if fw.get("stopped_by") != "peer_ended":
                failures.append("%s: the firmware stopped by %s, not by the emulator's end" % (tag, fw.get("stopped_by")))
        elif ticks is None or rate is None or dur is None:
            failures.append("%s: the firmware's summary has no ticks / rate_hz / duration_s" % tag)
        else:
            want = float(dur) * float(rate)
            print("      firmware ticks %d of %.0f (%.3f %%), missed deadlines %s, lateness max %s us" %
                  (ticks, want, 100.0 * (ticks - want) / want, find(fw, "missed_deadlines"), find(fw, "lateness_max_us")))
            if abs(ticks - want) > RATE_TOL * want:
                failures.append("%s: %d ticks, want %.0f +- 1 %%" % (tag, ticks, want))
        print("      emulator: received %d, unclaimed %d; socket rx_dropped %d; firmware unrouted %s" %
              (emu["emulator"]["rx_frames"], emu["emulator"]["unclaimed"], emu["socket"]["rx_dropped"],
               json.dumps(find(fw, "unrouted"))))
        if emu["scored_samples"] == 0:
            failures.append("%s: nothing scored" % tag)
        if not e["max"] <= PEAK_BOUND:
            failures.append("%s: peak error %.4f deg > %.3f" % (tag, e["max"], PEAK_BOUND))
        if tag == "clean" and lockstep:
            for k in ("rms", "max"):
                if abs(e[k] - ref[k]) > LOCKSTEP_TOL:
                    failures.append("clean: lockstep %s %.9f vs in-process %.9f: beyond %g deg" % (k, e[k], ref[k], LOCKSTEP_TOL))
        elif tag == "clean":
            if abs(e["rms"] - ref["rms"]) > RMS_TOL:
                failures.append("clean: rms %.5f vs in-process %.5f: beyond %.3f deg" % (e["rms"], ref["rms"], RMS_TOL))
            if abs(e["max"] - ref["max"]) > MAX_TOL:
                failures.append("clean: max %.5f vs in-process %.5f: beyond %.3f deg" % (e["max"], ref["max"], MAX_TOL))
        else:
            if emu["emulator"]["unclaimed"] == 0:
                failures.append("flood: the emulator counted no unclaimed frame (did the flood reach the bus?)")
            unrouted = find(fw, "unrouted_total")
            if unrouted is not None and unrouted == 0:
                failures.append("flood: the firmware counted no unrouted frame")
    for f in failures:
        print("FAIL:", f)
    print("full-stack vcan: %s" % ("FAILED" if failures else "passed"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
