#!/usr/bin/env bash
# Regenerates docs/gallery.md and its pictures: every scene of examples/thesis.sdfr and
# examples/thesis/, rendered by sdfray, shown beside its source. Models from ../shared/bench-models
# are added when that folder is present.   Usage: docs/make_gallery.sh [WIDTH HEIGHT]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
w=${1:-480}
h=${2:-270}
out="$root/docs/gallery"
mkdir -p "$out"
"$root/sdfray" --version >/dev/null   # builds if needed
bin="$root/build/sdfray"
md="$root/docs/gallery.md"
{
  echo "# Gallery"
  echo
  echo "Every scene below is in \`examples/\`, rendered by sdfray at ${w} x ${h}. Regenerate this page"
  echo "with \`docs/make_gallery.sh\`. The thesis figures are in the order of its chapters 4, 5 and 7."
  echo
} >"$md"
scenes=("$root/examples/thesis.sdfr")
for f in circle_translated rectangle_rotated segment_reflected union_2d subtraction_2d circle_distorted \
         prism plane capsule torus cylinder twisted_prism lit_scene materials_texture; do
  scenes+=("$root/examples/thesis/$f.sdfr")
done
for s in "${scenes[@]}"; do
  name=$(basename "$s" .sdfr)
  rel=${s#"$root/"}
  "$bin" render "$s" --width "$w" --height "$h" --quiet -o "$out/$name.png"
  {
    echo "## $name"
    echo
    echo "<img src=\"gallery/$name.png\" width=\"$w\" alt=\"$name\">"
    echo
    echo "\`$rel\`:"
    echo
    echo '```'
    cat "$s"
    echo '```'
    echo
  } >>"$md"
done
models="$root/../shared/bench-models"
if [ -f "$models/prospero.vm" ]; then
  "$bin" render "$models/prospero.vm" --width 512 --height 512 --quiet -o "$out/prospero.png"
  {
    echo "## prospero.vm"
    echo
    echo "<img src=\"gallery/prospero.png\" width=\"512\" alt=\"prospero\">"
    echo
    echo "\`sdfray render ../shared/bench-models/prospero.vm --width 512 --height 512\`: the Prospero"
    echo "challenge's tape (7,866 clauses), drawn with the \`sign\` style of .vm files."
    echo
  } >>"$md"
fi
if [ -f "$models/colonnade.vm" ]; then
  "$bin" render "$models/colonnade.vm" --width 480 --height 360 --quiet -o "$out/colonnade.png"
  {
    echo "## colonnade.vm"
    echo
    echo "<img src=\"gallery/colonnade.png\" width=\"480\" alt=\"colonnade\">"
    echo
    echo "\`sdfray render ../shared/bench-models/colonnade.vm --width 480 --height 360\`: a 3D .vm tape"
    echo "(808 clauses of min/max CSG) inside its frame, the cube [-1, 1]^3 (the flat faces are where"
    echo "the cube cuts the model), with the default camera of 3D .vm files (z up); \`--set eye=...\`"
    echo "moves it. Its field is not a distance: \`relaxation: \"auto\"\` estimates L = 35 by sampling."
    echo
  } >>"$md"
fi
for m in molecule trees; do
  [ -f "$models/$m.json" ] || continue
  "$bin" render "$models/$m.json" --width 640 --height 360 --quiet -o "$out/$m.png"
  case $m in
    molecule) what="1,001 spheres in a smooth-union tree 1,000 levels deep (k = 0.026), one colour" ;;
    trees) what="186 bevelled, rounded boxes in a smooth-union tree, five colours" ;;
  esac
  {
    echo "## $m.json"
    echo
    echo "<img src=\"gallery/$m.png\" width=\"640\" alt=\"$m\">"
    echo
    echo "\`sdfray render ../shared/bench-models/$m.json --width 640 --height 360\`: a CSG-JSON tree"
    echo "([cli.md](cli.md#csg-json-trees)), $what, with the default camera and light of .json files."
    echo
  } >>"$md"
done
echo "wrote $md"
