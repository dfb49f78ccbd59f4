#!/usr/bin/env bash
# Renders every shipped scene with every integrator (and, where ../shared/models exists,
# the test meshes) into DIR with the given caustic binary, so that two builds can be
# compared byte for byte:
#
#   scripts/golden.sh target/release/caustic /tmp/after
#   cmp -r /tmp/before /tmp/after   # or: diff -r
#
# Outputs per render: linear EXR, PNG, PFM and the render state (.cstate, which holds the
# scene hash and raw accumulators). Small images and few samples: this checks identity,
# not looks. One thread, so that a run's time says something about a single core (the
# bytes are the same on any number). Exit status: non-zero if a render fails.
set -euo pipefail
bin=$(realpath "$1")
out=$2
root=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
cd "$root"

render() { # name, scene (or empty), extra flags...
  local name=$1 scene=$2
  shift 2
  local integrators="whitted path photon sppm bdpt vcm"
  for integ in $integrators; do
    local stem="$out/$name-$integ"
    # shellcheck disable=SC2086
    "$bin" render $scene --integrator "$integ" --spp 4 --width 96 --height 72 --seed 7 \
      --threads 1 --quiet "$@" -o "$stem.exr" -o "$stem.png" -o "$stem.pfm" \
      -o "$stem.cstate" >/dev/null
  done
  "$bin" photons $scene --photons 20000 --shadow-photons -o "$out/$name-photons.png" >/dev/null
}

render builtin ""
for scene in scenes/*.toml scenes/report/*.toml scenes/models/*.gltf; do
  name=$(echo "${scene%.*}" | tr '/' '_')
  render "$name" "$scene"
done
models=../shared/models
if [ -d "$models" ]; then
  for mesh in "$models"/cornell-box/*.obj "$models"/stanford-bunny/*.obj "$models"/sponza-dabrovic/*.obj; do
    render "model_$(basename "${mesh%.*}")" "$mesh"
  done
fi
# Render states hold the absolute paths of the scene and the outputs and the render time
# (and so the header's length): keep the header without those and the raw film after it.
python3 - "$out" <<'PY'
import pathlib, sys
for p in pathlib.Path(sys.argv[1]).glob("*.cstate"):
    data = p.read_bytes()
    magic, length, rest = data.split(b"\n", 2)
    header, film = rest[: int(length)], rest[int(length):]
    kept = [l for l in header.split(b"\n") if not l.startswith((b"seconds = ", b"scene = ", b"outputs = "))]
    p.write_bytes(magic + b"\n" + b"\n".join(kept) + b"\n" + film)
PY
echo "$(ls "$out" | wc -l) files in $out"
