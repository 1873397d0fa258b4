#!/bin/bash
# Runs the four shipped flight scenarios (hover, manoeuvre, steps, lookdown_pan) with --compare on
# random gimbals (scripts/random_gimbal.py), one line per run: computed-torque and PID-only peak
# pointing error [deg], estimate error, final states and the first fault.
#   scripts/sweep_random_gimbals.sh FIRST LAST [OUTDIR]   (seeds FIRST..LAST; needs a built gimbal)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
gimbal=${GIMBAL:-$root/build/release/sim/cli/gimbal}
first=$1 last=$2 out=${3:-$(mktemp -d)}
mkdir -p "$out"
for i in $(seq "$first" "$last"); do
  desc=$(python3 "$root/scripts/random_gimbal.py" "$i" "$out/gimbal_$i.urdf")
  for f in hover manoeuvre steps lookdown_pan; do
    sed -e "s|^model = .*|model = \"$out/gimbal_$i.urdf\"|" "$root/sim/scenarios/$f.toml" > "$out/${f}_$i.toml"
    rc=0
    "$gimbal" sim --scenario "$out/${f}_$i.toml" --compare --json --no-progress > "$out/${f}_$i.json" 2> "$out/${f}_$i.err" || rc=$?
    python3 - "$out/${f}_$i.json" "$i" "$f" "$rc" "$desc" <<'P'
import json, sys
path, i, f, rc, desc = sys.argv[1:6]
try:
    d = json.load(open(path))
except ValueError:
    print(f"{i:>3} {f:13s} exit {rc}: {open(path[:-5] + '.err').read().strip()[:160]}")
    sys.exit()
def fault(r):
    e = [x for x in r["supervisor_events"] if x["reason"] != "none"]
    return f"{e[0]['reason']}@{e[0]['t_s']:.2f}s" if e else "-"
ct, pid = d["computed_torque"], d["pid_only"]
print(f"{i:>3} {f:13s} exit {rc}  CT {ct['pointing_error_deg']['max']:8.4f} (est {ct['estimate_error_deg']['max']:.4f}, "
      f"{ct['final_state']}, {fault(ct)})  PID {pid['pointing_error_deg']['max']:8.4f} ({pid['final_state']}, {fault(pid)})  {desc}")
P
  done
done
