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
$ANTPLAN render missions/bigtujunga-valley.yaml -o $out/map-bigtujunga-valley.png \
  --algorithms refined,improved,astar --width 800 --height 560

# The paper's Figures 6-9 (10x10) and 11-14 (30x30): 30 seeded runs, as in the paper.
for m in paper-10x10 paper-30x30; do
  $ANTPLAN bench missions/$m.yaml --runs 30 --algorithms refined,improved,baseline \
    --plot "$tmp/$m" > /dev/null
  for stem in length height_sd turns index; do
    cp "$tmp/$m/$stem.png" "$out/bench-$m-$stem.png"
  done
done
ls -l $out/*.png
