#!/bin/sh
# Case (f) quick_rods. state.json and in.deck are written by
#   cargo run --release --example liggghts_shear_cases -- f-state validation/liggghts/quick_rods
#   cargo run --release --example liggghts_shear_cases -- f-deck validation/liggghts/quick_rods 283000 135900
# This runs LIGGGHTS (about 6 minutes, serial), keeps walls.avg and a shortened log (no thermo rows, no
# per-atom/insertion echo lines), and reads the body dump (400 MB, not committed) back through
# granalign's observer into liggghts_timeseries.csv.
set -e
cd "$(dirname "$0")"
tmp=$(mktemp -d)
cp in.deck rod.multisphere "$tmp/"
(cd "$tmp" && liggghts -in in.deck > /dev/null)
cp "$tmp/walls.avg" .
awk '/^ +Step /{print; skip=1; next} /^Loop time/{skip=0} skip && /^ +[0-9]/{next} {print}' "$tmp/log.liggghts" |
  grep -v -E "^(create_atoms|Created|region +rb|fix +ins|unfix +ins|INFO: Particle insertion|INFO: Resetting|  inserted |  -> )" > log.liggghts
(cd ../../.. && cargo run --release --example liggghts_shear_cases -- f-process validation/liggghts/quick_rods "$tmp" 283000 135900)
rm -rf "$tmp"
