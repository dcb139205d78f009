#!/bin/sh
# Case (e) shear_box: run LIGGGHTS on in.deck (written with state.json by
#   cargo run --release --example liggghts_shear_cases -- e validation/liggghts/shear_box)
# and keep the committed subset of its every-step dumps (the full ones are 450 MB):
# atoms at steps 0..20, bodies at steps 0..20 and every 100 steps; the thermo table (every step) stays in log.liggghts.
set -e
cd "$(dirname "$0")"
tmp=$(mktemp -d)
cp in.deck rod.multisphere "$tmp/"
(cd "$tmp" && liggghts -in in.deck > /dev/null)
keep() { awk -v mode="$1" '/^ITEM: TIMESTEP/{getline s; k = (s <= 20) || (mode == "bodies" && s % 100 == 0); if (k) print "ITEM: TIMESTEP\n" s; next} k' "$2"; }
keep atoms "$tmp/dump.atoms.liggghts" > dump.atoms.liggghts
keep bodies "$tmp/dump.bodies.liggghts" > dump.bodies.liggghts
cp "$tmp/log.liggghts" log.liggghts
rm -rf "$tmp"
