#!/bin/sh
# The full-stack vcan test (label vcan; tests/vcan/run_in_uml.sh runs it inside User-Mode Linux):
#   1. the in-process CAN SIL (`gimbal sim --can-config`) of the scenario: the reference;
#   2. `gimbal emulate --can vcan0` and the firmware (gimbal-fw, or the stand-in) as two
#      processes, in lockstep (hal/lockstep.hpp: simulated time, one period per sync): the
#      emulator's plant-truth pointing error must equal the reference's within the tolerance
#      (check.py), one firmware tick per emulated period;
#   3. the same with cangen flooding vcan0: error bound kept, rejects counted.
# Usage: run_fullstack.sh GIMBAL SCENARIO CONFIG WORKDIR -- FIRMWARE [ARGS...]
# The firmware gets --config CONFIG --interface vcan0 --duration S --json --no-realtime
# --lockstep appended. Environment: FULLSTACK_FLOOD (cangen arguments after the interface;
# default "-g 1 -e -I r -L r -D r" in lockstep: inside UML a denser flood slows the two
# processes' round trips tenfold (docs/performance.md); "-g 0.1 ..." in real time),
# FULLSTACK_NO_FLOOD=1 skips step 3,
# FULLSTACK_REALTIME=1 runs both processes on the wall clock instead (--trigger timer; User-Mode
# Linux on a loaded 2-core machine does not pace that: docs/performance.md).
set -u
gimbal=$1; scenario=$2; config=$3; work=$4; shift 4
[ "${1:-}" = "--" ] && shift
iface=vcan0
here=$(dirname "$0")
mkdir -p "$work" || exit 2
# The emulated plant runs the scenario's start-up + duration; the firmware starts right after
# it and runs 0.3 s longer, so that it drives the plant to the end.
seconds=$(sed -n 's/^startup *= *\([0-9.]*\).*/\1/p; s/^duration *= *\([0-9.]*\).*/\1/p' "$scenario" | awk '{ s += $1 } END { print s }')
fw_seconds=$(awk "BEGIN { print $seconds + 0.3 }")

echo "== in-process CAN SIL ($seconds s)"
"$gimbal" sim --scenario "$scenario" --can-config "$config" --json --no-progress > "$work/reference.json"
[ -s "$work/reference.json" ] || { echo "FAIL: no reference"; exit 1; }

if [ "${FULLSTACK_REALTIME:-0}" = 1 ]; then
  emu_mode="--step-ms ${FULLSTACK_STEP_MS:-1}"; fw_mode="--trigger timer"; fw_for=$fw_seconds
  flood=${FULLSTACK_FLOOD:--g 0.1 -e -I r -L r -D r}
else
  emu_mode="--lockstep"; fw_mode="--lockstep"; fw_for=0  # the emulator's end (sync -1) ends the firmware
  flood=${FULLSTACK_FLOOD:--g 1 -e -I r -L r -D r}
fi
run_pair() {  # $1: tag; then the firmware command
  tag=$1; shift
  # shellcheck disable=SC2086
  "$gimbal" emulate --can $iface --scenario "$scenario" --config "$config" --duration "$seconds" $emu_mode --json \
    > "$work/emulate_$tag.json" 2> "$work/emulate_$tag.err" &
  emu=$!
  # shellcheck disable=SC2086
  "$@" --config "$config" --interface $iface --duration "$fw_for" --json --no-realtime $fw_mode \
    > "$work/firmware_$tag.json" 2> "$work/firmware_$tag.err"
  fw_rc=$?
  wait $emu; emu_rc=$?
  echo "   $tag: emulate exit $emu_rc, firmware exit $fw_rc"
  cat "$work/emulate_$tag.err" "$work/firmware_$tag.err"
  [ $emu_rc -eq 0 ] && [ $fw_rc -eq 0 ]
}

echo "== emulate and firmware on $iface"
run_pair clean "$@" || exit 1
if [ "${FULLSTACK_NO_FLOOD:-0}" != 1 ]; then
  echo "== the same under cangen $iface $flood"
  # shellcheck disable=SC2086
  cangen $iface $flood &
  gen=$!
  run_pair flood "$@"; rc=$?
  kill $gen 2>/dev/null; wait $gen 2>/dev/null
  [ $rc -eq 0 ] || exit 1
fi
exec python3 "$here/check.py" "$work"
