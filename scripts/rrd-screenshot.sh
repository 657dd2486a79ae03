#!/usr/bin/env bash
# A picture of a recording as the Rerun viewer opens it: the real viewer on a virtual display (software Vulkan, no
# GPU needed), one screenshot, then quit. It made docs/task2.png (README, "The two commands"):
#
#   scripts/rrd-screenshot.sh recordings/task2.rrd docs/task2.png 1600x1000 1100
#
# Arguments: the recording, the PNG to write, the window size (1600x1000) and, optionally, the width to scale the
# picture down to (with Pillow, which tests/requirements.txt brings with matplotlib).
# Needs: the viewer of the rerun-sdk in tests/requirements.txt, run with the tests' Python (LTL_TWIN_PYTHON, else
# the checkout's .venv/bin/python, else python3), and Xvfb, xdotool and Mesa's software Vulkan driver (Debian and
# Ubuntu: apt-get install xvfb xdotool mesa-vulkan-drivers). Writes nothing but OUT.png (its own temporary folder
# is removed); exits 2 on a bad argument or a missing tool, 1 when the viewer made no picture.
set -euo pipefail
usage="usage: scripts/rrd-screenshot.sh FILE.rrd OUT.png [WIDTHxHEIGHT] [SCALED_WIDTH]"
rrd=${1:?$usage}
out=${2:?$usage}
size=${3:-1600x1000}
scaled=${4:-}
fail() { echo "rrd-screenshot: $*" >&2; exit 2; }
[ -f "$rrd" ] || fail "no such recording: $rrd"
[[ $size =~ ^[0-9]+x[0-9]+$ ]] || fail "the window size is WIDTHxHEIGHT in pixels (1600x1000), not '$size'"
[[ -z $scaled || $scaled =~ ^[0-9]+$ ]] || fail "the scaled width is a number of pixels (1100), not '$scaled'"
[ -d "$(dirname "$out")" ] || fail "no folder for $out"
checkout=$(cd "$(dirname "$0")/.." && pwd)
python=${LTL_TWIN_PYTHON:-}
if [ -z "$python" ]; then
  if [ -x "$checkout/.venv/bin/python" ]; then python=$checkout/.venv/bin/python; else python=python3; fi
fi
missing=()
command -v Xvfb >/dev/null || missing+=(xvfb)
command -v xdotool >/dev/null || missing+=(xdotool)
ls /usr/share/vulkan/icd.d/lvp_icd.*.json >/dev/null 2>&1 || missing+=(mesa-vulkan-drivers)
[ ${#missing[@]} -eq 0 ] || fail "missing ${missing[*]}: apt-get install ${missing[*]}"
"$python" -c 'import rerun' 2>/dev/null \
  || fail "the Python $python has no rerun-sdk: install tests/requirements.txt (the README's test command makes the venv .venv with it), or set LTL_TWIN_PYTHON"

work=$(mktemp -d "${TMPDIR:-/tmp}/ltl-twin-screenshot.XXXXXX")
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
# A display number no other X server holds.
display=
for n in $(seq 90 190); do
  if [ ! -e "/tmp/.X$n-lock" ] && [ ! -e "/tmp/.X11-unix/X$n" ]; then display=:$n; break; fi
done
[ -n "$display" ] || fail "no free X display number in 90..190"
Xvfb "$display" -screen 0 "${size}x24" -nolisten tcp >"$work/xvfb.log" 2>&1 &
pids+=($!)
for _ in $(seq 50); do DISPLAY=$display xdotool getmouselocation >/dev/null 2>&1 && break; sleep 0.1; done
# The pointer starts at the screen's centre, over the 3D view, where the viewer shows a hover tooltip: keep it in
# the top-left corner, over the empty top bar, so that the picture shows what a user sees before touching the
# mouse. The viewer reads the pointer from motion events only once its window is up, so keep moving it a pixel.
( while :; do
    DISPLAY=$display xdotool mousemove 2 2 >/dev/null 2>&1; sleep 0.05
    DISPLAY=$display xdotool mousemove 1 1 >/dev/null 2>&1; sleep 0.05
  done ) &
pids+=($!)
port=$((20000 + RANDOM % 20000))
shot=$work/shot.png
# The viewer exits non-zero after saving the picture: the picture is checked instead.
DISPLAY=$display XDG_RUNTIME_DIR=$work timeout 180 "$python" -m rerun --port "$port" --window-size "$size" \
  --screenshot-to "$shot" "$rrd" >"$work/viewer.log" 2>&1 || true
if [ ! -s "$shot" ] || [ "$(stat -c %s "$shot")" -lt 10000 ]; then
  echo "rrd-screenshot: the viewer made no picture; it said:" >&2
  grep -i -E 'error|panic' "$work/viewer.log" | head -5 >&2
  exit 1
fi
if [ -n "$scaled" ]; then
  "$python" - "$shot" "$scaled" <<'PY' || fail "cannot scale the picture (Pillow comes with tests/requirements.txt)"
import sys
from PIL import Image
path, width = sys.argv[1], int(sys.argv[2])
picture = Image.open(path)
height = round(picture.height * width / picture.width)
picture.convert("RGB").resize((width, height), Image.LANCZOS).save(path, optimize=True)
PY
fi
mv "$shot" "$out"
echo "$out"
