#!/bin/sh
# Regenerates the LIGGGHTS reference of the rolling-resistance validation (docs/validation.md):
# the level plane (v0 = 0.1 m/s, 0.25 s) and the incline at 0.8, 1.25 and 2 atan(mu_r) from rest
# (0.25 s). Made with LIGGGHTS-PUBLIC 3.8.0 (Debian package liggghts 3.8.0) by
#   cd tests/data/liggghts_reference && sh make_reference.sh
set -e
run() {
  liggghts -echo none -screen none -log none -var theta "$1" -var data "$2" -var end 12500 \
    -var out "$3" -in in.rolling
}
run 0 ../validation_cases/rolling_sphere.data rolling_plane_liggghts.txt
# atan(0.1) = 5.7106 degrees
run 4.5685 rolling_sphere_rest.data incline_0.8_liggghts.txt
run 7.1383 rolling_sphere_rest.data incline_1.25_liggghts.txt
run 11.4212 rolling_sphere_rest.data incline_2.0_liggghts.txt
