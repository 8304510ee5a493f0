#!/bin/sh
# Regenerates test6_lammps.csv and test5_lammps.csv, the LAMMPS side of Chung & Ooi's Tests 6
# (in.test6, spheres on a plane) and 5 (in.test5, pairs of spheres), for each tangential model. Made with LAMMPS 29 Sep 2021 - Update 2 (Debian 12 package `lammps`, `lmp`):
#   cd tests/data/lammps_reference && sh make_reference.sh
# Columns: model (grainflow's name), angle_deg (incident, from the normal), vt_ratio (rebound over
# incident tangential velocity of the centre), cp_ratio (the same for the contact point,
# v_x - R w_y), omega_rad_s (rebound spin w_y), vn_ratio (normal restitution).
# test5_lammps.csv: model, vt_rel (relative tangential velocity, m/s), vx, vz, wy (the rebound of
# the first sphere of each pair, m/s and rad/s).
set -e
python3 make_test6_spheres.py
python3 make_test5_pairs.py
out=test6_lammps.csv
echo "model,angle_deg,vt_ratio,cp_ratio,omega_rad_s,vn_ratio" > "$out"
for pair in history:mindlin mindlin_force:mindlin/force mindlin_rescale:mindlin_rescale \
            mindlin_rescale_force:mindlin_rescale/force; do
  name=${pair%%:*}
  model=${pair#*:}
  lmp -var model "$model" -in in.test6 -log none -screen none
  python3 reduce_dump.py "$name" final.dump >> "$out"
done
out5=test5_lammps.csv
echo "model,vt_rel,vx,vz,wy" > "$out5"
for pair in history:mindlin mindlin_force:mindlin/force mindlin_rescale:mindlin_rescale \
            mindlin_rescale_force:mindlin_rescale/force; do
  name=${pair%%:*}
  model=${pair#*:}
  lmp -var model "$model" -in in.test5 -log none -screen none
  python3 reduce_test5.py "$name" final.dump >> "$out5"
done
rm -f final.dump
rm -rf __pycache__
