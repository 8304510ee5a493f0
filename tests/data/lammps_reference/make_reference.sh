#!/bin/sh
# Regenerates test6_lammps.csv, the LAMMPS side of Chung & Ooi's Test 6 (in.test6), for each
# tangential model. Made with LAMMPS 29 Sep 2021 - Update 2 (Debian 12 package `lammps`, `lmp`):
#   cd tests/data/lammps_reference && sh make_reference.sh
# Columns: model (grainflow's name), angle_deg (incident, from the normal), vt_ratio (rebound over
# incident tangential velocity of the centre), cp_ratio (the same for the contact point,
# v_x - R w_y), omega_rad_s (rebound spin w_y), vn_ratio (normal restitution).
set -e
python3 make_test6_spheres.py
out=test6_lammps.csv
echo "model,angle_deg,vt_ratio,cp_ratio,omega_rad_s,vn_ratio" > "$out"
for pair in history:mindlin mindlin_force:mindlin/force mindlin_rescale:mindlin_rescale \
            mindlin_rescale_force:mindlin_rescale/force; do
  name=${pair%%:*}
  model=${pair#*:}
  lmp -var model "$model" -in in.test6 -log none -screen none
  python3 reduce_dump.py "$name" final.dump >> "$out"
done
rm -f final.dump
