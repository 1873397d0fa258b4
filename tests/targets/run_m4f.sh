#!/usr/bin/env bash
# The Cortex-M4F images, built with the m4f preset from the host build's gimbal CLI (it makes
# the model constants), then run in QEMU mps2-an386. Called by ctest (tests/targets):
#   run_m4f.sh build SOURCE_DIR HOST_GIMBAL      configure + build build/m4f (images checked at link)
#   run_m4f.sh loop SOURCE_DIR                   run the loop-only image, check its report
#   run_m4f.sh stack SOURCE_DIR                  worst-case stack of the tick and of the image
#   run_m4f.sh size SOURCE_DIR                   the loop image's flash and RAM against issue 5's budgets
#   run_m4f.sh plant SOURCE_DIR HOST_HOVER       run the plant image, compare its summary with
#                                                the host build of the same run (gimbal_hover_host)
set -euo pipefail
mode=$1 src=$2
bin="$src/build/m4f"
case "$mode" in
  build)
    host_gimbal=$3
    cmake --preset m4f -S "$src" -DGIMBAL_HOST_GIMBAL="$host_gimbal" > "$bin.configure.log" 2>&1 ||
      { cat "$bin.configure.log"; exit 1; }
    cmake --build "$bin" -j "$(nproc)" --target gimbal_loop_m4f gimbal_mps2_an386
    ;;
  loop)
    elf="$bin/firmware/targets/cortex_m/gimbal_loop_m4f.elf"
    [ -f "$elf" ] || { echo "run_m4f: $elf missing: the m4f_build test builds it"; exit 1; }
    # The semihosting console writes to QEMU's stderr.
    status=0
    out=$(timeout 120 qemu-system-arm -M mps2-an386 -nographic -semihosting -icount shift=0 -kernel "$elf" 2>&1) || status=$?
    echo "$out"
    grep -q "torque finite: yes" <<<"$out" || { echo "run_m4f: no finite-torque report"; exit 1; }
    grep -q "instructions per active tick" <<<"$out" || { echo "run_m4f: no instruction count"; exit 1; }
    exit $status
    ;;
  stack)
    ci="$bin/firmware/targets/cortex_m/CMakeFiles/gimbal_loop_m4f.dir/loop_image.cpp.ci"
    python3 "$src/firmware/targets/cortex_m/stack_usage.py" 'Controller<S, N>::tick\(' "$ci"
    report=$(python3 "$src/firmware/targets/cortex_m/stack_usage.py" '^int image_main\(\)' "$ci")
    echo "$report" | head -1
    need=$(echo "$report" | head -1 | sed -E 's/.*: ([0-9]+) bytes worst case/\1/')
    have=$(grep -oE -- '--defsym=_stack_size=0x[0-9a-fA-F]+' "$bin/build.ninja" | head -1 | sed 's/.*=//')
    have=$((have))
    echo "stack reserved for the loop image: $have bytes, worst case $need bytes"
    [ "$need" -le "$have" ] || { echo "run_m4f: the worst-case stack exceeds the reservation"; exit 1; }
    ;;
  size)
    # Flash: text (vectors, code, rodata, exidx) + data's load image; RAM: data + bss (the
    # stack's reservation included). Budgets: 64 KiB and 16 KiB (docs/performance.md, issue 5).
    elf="$bin/firmware/targets/cortex_m/gimbal_loop_m4f.elf"
    [ -f "$elf" ] || { echo "run_m4f: $elf missing: the m4f_build test builds it"; exit 1; }
    read -r text data bss _ < <(arm-none-eabi-size "$elf" | tail -1)
    flash=$((text + data)) ram=$((data + bss))
    echo "loop image: flash $flash B of 65536, RAM $ram B of 16384 (text $text, data $data, bss $bss)"
    [ "$flash" -le 65536 ] || { echo "run_m4f: the loop image's flash exceeds 64 KiB"; exit 1; }
    [ "$ram" -le 16384 ] || { echo "run_m4f: the loop image's RAM exceeds 16 KiB"; exit 1; }
    ;;
  plant)
    # Without -icount: QEMU runs the same instructions about twice as fast, and the instruction
    # counts are the loop image's test (`make targets` prints this image's with -icount).
    host_hover=$3
    elf="$bin/sim/targets/mps2_an386/gimbal_mps2_an386.elf"
    [ -f "$elf" ] || { echo "run_m4f: $elf missing: the m4f_build test builds it"; exit 1; }
    status=0
    out=$(timeout 240 qemu-system-arm -M mps2-an386 -nographic -semihosting -kernel "$elf" 2>&1) || status=$?
    echo "$out"
    [ $status -eq 0 ] || { echo "run_m4f: the plant image exited $status"; exit 1; }
    ref=$("$host_hover") || { echo "$ref"; echo "run_m4f: the host run failed"; exit 1; }
    echo "$ref"
    # Float round-off (newlib against glibc, arm-none-eabi-gcc's fused multiply-adds against the
    # host's separate ones) grows in the closed loop over 3.6 s into a different noise path. Over
    # six round-off variants of one loop (the image, the host, the host with FMA, each of two
    # commits) rms spread 0.0960 to 0.0977 deg (1.8 %) and max 0.1517 to 0.1580 deg (4 %) when
    # the run's errors were ten times larger. With today's (session 16: the host, the host built
    # -march=x86-64-v3 with FMA, before and after the base-rate filter, and the image) rms spread
    # 0.01082 to 0.01146 deg (5.8 %) and max, one extreme of a 1 s score, 0.02288 to 0.02677 deg
    # (17 %): the bounds are 10 % on rms and 25 % on max (a broken float path moves them by
    # factors).
    python3 - "$out" "$ref" <<'PY'
import re, sys
def summary(text):
    m = re.search(r"ticks (\d+), active from tick (-?\d+), scored (\d+)", text)
    e = re.search(r"pointing error deg: rms ([0-9.]+) max ([0-9.]+)", text)
    if not m or not e:
        sys.exit("run_m4f: no summary in:\n" + text)
    return [int(x) for x in m.groups()], [float(x) for x in e.groups()]
(qt, qe), (ht, he) = summary(sys.argv[1]), summary(sys.argv[2])
TOL = {"rms": 0.10, "max": 0.25}  # relative to the host's
print("QEMU image: ticks/active/scored %s, rms %.6f max %.6f" % (qt, qe[0], qe[1]))
print("host float: ticks/active/scored %s, rms %.6f max %.6f" % (ht, he[0], he[1]))
bad = []
if abs(qt[1] - ht[1]) > 2: bad.append("activation tick %d vs %d" % (qt[1], ht[1]))
for name, a, b in (("rms", qe[0], he[0]), ("max", qe[1], he[1])):
    if abs(a - b) > TOL[name] * b: bad.append("%s %.6f vs %.6f: beyond %g %%" % (name, a, b, 100 * TOL[name]))
for b in bad: print("FAIL:", b)
sys.exit(1 if bad else 0)
PY
    ;;
  *) echo "run_m4f: unknown mode $mode" >&2; exit 2 ;;
esac
