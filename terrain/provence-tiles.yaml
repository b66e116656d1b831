# The SRTM3 tiles N43E006 and N43E007 (Provence and the Alpes-Maritimes) as one terrain: a tile set,
# read for the area each mission needs (its places, zones and fence, plus its terrain_margin_m), across
# the 7°E seam the two tiles share. Voids (N43E007 has 4) are filled from their neighbours.
name: provence-tiles
tiles: {folder: srtm3-provence}
voids: fill
