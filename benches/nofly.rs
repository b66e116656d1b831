//! Rasterising "comb" no-fly polygons over the SRTM tile's grid (1201 × 1201 cells of 3″): teeth
//! that run from 6° south of the tile to 23° north of it, so that every tooth edge is some
//! 35 000 cells long and mostly off the grid (issue 21: 100 vertices took 3.5-5 s and 156 MB,
//! 400 took 20 s and 629 MB, 10 000 would have needed about 16 GB).

use antplan::geo::{Georef, LatLon};
use antplan::terrain::{rasterise_no_fly, Grid};
use criterion::{criterion_group, criterion_main, Criterion};

/// The tile's grid: lat 47° .. 46°, lon 8° .. 9°, flat.
fn tile_grid() -> Grid {
    let mut g = Grid::flat(1201, 1201);
    g.set_georef(Some(Georef::Geographic {
        nw_corner: LatLon {
            lat_deg: 47.0 + 0.5 / 1200.0,
            lon_deg: 8.0 - 0.5 / 1200.0,
        },
        cell_lat_deg: 1.0 / 1200.0,
        cell_lon_deg: 1.0 / 1200.0,
    }));
    g
}

/// A comb of about `vertices` vertices over the tile: a base at 40° N, teeth up to 70° N.
pub fn comb(vertices: usize) -> Vec<LatLon> {
    let teeth = ((vertices - 1) / 4).max(1);
    let w = 1.0 / teeth as f64;
    let ll = |lat_deg, lon_deg| LatLon { lat_deg, lon_deg };
    let mut p = vec![ll(40.0, 8.0)];
    for k in 0..teeth {
        let x0 = 8.0 + k as f64 * w;
        let x1 = x0 + w / 2.0;
        p.push(ll(70.0, x0));
        p.push(ll(70.0, x1));
        p.push(ll(46.5, x1));
        p.push(ll(46.5, x0 + w));
    }
    p.pop();
    p.push(ll(40.0, 9.0));
    p
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("nofly_comb");
    group.sample_size(10);
    for n in [100, 400, 10_000] {
        let polygon = comb(n);
        group.bench_function(format!("{}_vertices", polygon.len()), |b| {
            b.iter(|| {
                let mut g = tile_grid();
                rasterise_no_fly(&mut g, &polygon).expect("the comb rasterises")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
