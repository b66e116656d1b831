#!/usr/bin/env bash
# Regenerates the README's pictures in docs/img/ from the shipped missions (seeded: the same code
# gives the same pictures). Run from anywhere:   bash docs/img/make.sh
# ANTPLAN overrides the command (default: a release build through cargo), e.g.
#   ANTPLAN=target/release/antplan bash docs/img/make.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
ANTPLAN=${ANTPLAN:-"cargo run --release --quiet --"}
out=docs/img
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Mission maps: the paper's two grids with its two algorithms and the A* optimum, and a real
# terrain (Big Tujunga, SRTM-derived 180 m grid) with the product's refined colony.
$ANTPLAN render missions/paper-10x10.yaml -o $out/map-paper-10x10.png \
  --algorithms improved,baseline,astar --width 640 --height 620
$ANTPLAN render missions/paper-30x30.yaml -o $out/map-paper-30x30.png \
  --algorithms improved,baseline,astar --width 720 --height 700
$ANTPLAN render missions/fenced-30x30.yaml -o $out/map-fenced-30x30.png \
  --algorithms refined --width 720 --height 700
$ANTPLAN render missions/bigtujunga-valley.yaml -o $out/map-bigtujunga-valley.png \
  --algorithms refined,improved,astar --width 800 --height 560

# Elevation profiles: the Alps crossing with the energy profile (default) and the lowest one, and
# bigtujunga-200 in a 120 m band (clearance 30 m).
$ANTPLAN render missions/alps-valley.yaml --profile -o $out/profile-alps-valley.png --width 800 --height 440
sed "s|^terrain: ../|terrain: $PWD/|" missions/alps-valley.yaml > "$tmp/alps-lowest.yaml"
echo "altitude: {profile: lowest}" >> "$tmp/alps-lowest.yaml"
$ANTPLAN render "$tmp/alps-lowest.yaml" --profile -o $out/profile-alps-valley-lowest.png --width 800 --height 440
sed "s|^terrain: ../|terrain: $PWD/|; s|^clearance_m: 60|clearance_m: 30|" missions/bigtujunga-200.yaml > "$tmp/bt-band.yaml"
echo "max_agl_m: 120" >> "$tmp/bt-band.yaml"
$ANTPLAN render "$tmp/bt-band.yaml" --profile -o $out/profile-bigtujunga-200-band.png --width 800 --height 440

# Planned vs flown on ArduCopter SITL: tracks recorded by `cargo test --test sitl_fly` (saved in
# target/tmp/sitl/; the alps one thinned to every 10th position) and kept here as GeoJSON.
$ANTPLAN render missions/paper-30x30.yaml -o $out/sitl-paper-30x30.png --algorithms refined \
  --width 720 --height 700 --track $out/sitl-paper-30x30-track.geojson \
  --track-label "flown on ArduCopter SITL (GLOBAL_POSITION_INT, 5 Hz)"
$ANTPLAN render missions/alps-valley.yaml -o $out/sitl-alps-valley.png --algorithms refined \
  --width 800 --height 760 --track $out/sitl-alps-valley-track.geojson \
  --track-label "flown on ArduCopter SITL over this DEM (antplan's terrain answers)"

# The paper's Figures 6-9 (10x10) and 11-14 (30x30): 30 seeded runs, as in the paper.
for m in paper-10x10 paper-30x30; do
  $ANTPLAN bench missions/$m.yaml --runs 30 --algorithms refined,improved,baseline \
    --plot "$tmp/$m" > /dev/null
  for stem in length height_sd turns index; do
    cp "$tmp/$m/$stem.png" "$out/bench-$m-$stem.png"
  done
done
ls -l $out/*.png
