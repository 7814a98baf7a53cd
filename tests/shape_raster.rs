//! Target shapes: the reference bitmaps, the shipped polygon files, placement, queries and bad inputs.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use swarmlens::task::shape::{HeightOf, PngOptions, Shape, ShapePlacement};

const HALF_WIDTH: f64 = 2.4;
const SHIPPED: [&str; 7] = ["star", "letter_b", "t", "l", "cross", "ring", "hexagon"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn reference(name: &str) -> PathBuf {
    root().join("tests/data/shapes-reference").join(name)
}

fn shipped(name: &str) -> PathBuf {
    root().join("worlds/shapes").join(format!("{name}.toml"))
}

fn all_shapes() -> Vec<Shape> {
    let mut shapes: Vec<Shape> = SHIPPED
        .iter()
        .map(|n| Shape::load(shipped(n)).unwrap())
        .collect();
    shapes.push(Shape::load(reference("1.png")).unwrap());
    shapes.push(Shape::load(reference("7.png")).unwrap());
    shapes
}

fn within(value: f64, target: f64, rel: f64) -> bool {
    (value - target).abs() <= rel * target
}

/// Bounding box of the cell squares: (min x, max x, min y, max y).
fn extent(shape: &Shape) -> [f64; 4] {
    let h = shape.l_cell / 2.0;
    let mut e = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for c in &shape.cells {
        e[0] = e[0].min(c[0] - h);
        e[1] = e[1].max(c[0] + h);
        e[2] = e[2].min(c[1] - h);
        e[3] = e[3].max(c[1] + h);
    }
    e
}

fn has_four_neighbour(shape: &Shape, i: usize) -> bool {
    let c = shape.cells[i];
    let l = shape.l_cell;
    shape.cells.iter().enumerate().any(|(j, d)| {
        j != i && {
            let dist = (c[0] - d[0]).hypot(c[1] - d[1]);
            (dist - l).abs() < 1e-6 * l
        }
    })
}

#[test]
fn reference_pngs_match_reference_counts() {
    for (file, cells, l_cell) in [("1.png", 497.0, 0.061), ("7.png", 510.0, 0.063)] {
        let shape = Shape::from_png(reference(file), PngOptions::default()).unwrap();
        let e = extent(&shape);
        println!(
            "{file}: {} cells, l_cell {:.4} m, cells span {:.3} x {:.3} m",
            shape.cells.len(),
            shape.l_cell,
            e[1] - e[0],
            e[3] - e[2]
        );
        assert!(
            within(shape.cells.len() as f64, cells, 0.10),
            "{file}: {} cells, expected about {cells}",
            shape.cells.len()
        );
        assert!(
            within(shape.l_cell, l_cell, 0.10),
            "{file}: l_cell {}, expected about {l_cell}",
            shape.l_cell
        );
        // The default scales the span of the cell centres to 2.2 m.
        assert!((e[3] - e[2] - shape.l_cell - 2.2).abs() < 1e-9);
        assert!(
            (e[0] + e[1]).abs() < 1e-9 && (e[2] + e[3]).abs() < 1e-9,
            "not centred"
        );
        assert_eq!(shape.name, file.trim_end_matches(".png"));
    }
}

#[test]
fn png_options_change_the_grid() {
    let crop = |cell_px, height_m| {
        Shape::from_png(
            reference("1.png"),
            PngOptions {
                cell_px,
                height_m,
                height_of: HeightOf::Crop,
            },
        )
        .unwrap()
    };
    let (fine, coarse) = (crop(36, 2.2), crop(72, 4.4));
    // The star's crop is 1524 px tall (its tips reach far beyond its cells).
    assert!(
        within(fine.l_cell, 36.0 * 2.2 / 1524.0, 1e-12),
        "{}",
        fine.l_cell
    );
    // Twice the cell in pixels: about a quarter of the cells; twice the height too: 4 x l_cell.
    assert!(within(
        coarse.cells.len() as f64,
        fine.cells.len() as f64 / 4.0,
        0.2
    ));
    assert!(within(coarse.l_cell, 4.0 * fine.l_cell, 1e-9));
    // The default scales the span of the cell centres (37 rows: 36 spacings) to 2.2 m.
    let centres = Shape::from_png(reference("1.png"), PngOptions::default()).unwrap();
    assert_eq!(centres.cells.len(), fine.cells.len());
    assert!(
        within(centres.l_cell, 2.2 / 36.0, 1e-12),
        "{}",
        centres.l_cell
    );
    let squares = Shape::from_png(
        reference("1.png"),
        PngOptions {
            height_of: HeightOf::CellSquares,
            ..PngOptions::default()
        },
    )
    .unwrap();
    assert!(
        within(squares.l_cell, 2.2 / 37.0, 1e-12),
        "{}",
        squares.l_cell
    );
    let e = extent(&squares);
    assert!((e[3] - e[2] - 2.2).abs() < 1e-9);
}

#[test]
fn shipped_shapes_load_with_sane_counts() {
    for name in SHIPPED {
        let shape = Shape::load(shipped(name)).unwrap();
        let e = extent(&shape);
        println!(
            "{name}: {} cells, l_cell {:.4} m, cells span {:.3} x {:.3} m, r_avoid(30) {:.2} m",
            shape.cells.len(),
            shape.l_cell,
            e[1] - e[0],
            e[3] - e[2],
            shape.r_avoid(30)
        );
        assert_eq!(shape.name, name);
        assert!(
            (380..=600).contains(&shape.cells.len()),
            "{name}: {} cells",
            shape.cells.len()
        );
        assert!(within(shape.l_cell, 2.2 / 36.0, 1e-12));
        assert!(e[3] - e[2] <= 2.2 + 1e-9 && e[1] - e[0] <= 2.6);
        assert!(
            (e[0] + e[1]).abs() < 1e-9 && (e[2] + e[3]).abs() < 1e-9,
            "{name}: not centred"
        );
        for i in 0..shape.cells.len() {
            assert!(
                has_four_neighbour(&shape, i),
                "{name}: cell {i} is isolated"
            );
        }
    }
}

#[test]
fn cell_aligned_cross_is_exact() {
    // Arms 8 cells wide on a 36 x 36 grid, edges on grid lines: 2 * 36 * 8 - 64 cells.
    let shape = Shape::load(shipped("cross")).unwrap();
    assert_eq!(shape.cells.len(), 2 * 36 * 8 - 64);
}

#[test]
fn placement_keeps_every_cell_inside_the_arena() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for shape in all_shapes() {
        let r = shape.l_cell * std::f64::consts::FRAC_1_SQRT_2;
        let mut clipped = 0;
        for _ in 0..1000 {
            let placement = shape.random_placement(&mut rng, HALF_WIDTH).unwrap();
            assert!(placement.rotation.abs() <= std::f64::consts::PI);
            assert!(placement.offset.iter().all(|v| v.abs() <= 1.4));
            let placed = shape.placed(&placement);
            assert_eq!(placed.len(), shape.cells.len());
            for c in placed.cells() {
                assert!(
                    c[0].abs() + r <= HALF_WIDTH + 1e-9 && c[1].abs() + r <= HALF_WIDTH + 1e-9,
                    "{}: cell {c:?} leaves the arena under {placement:?}",
                    shape.name
                );
            }
            // An offset that already fits is left alone.
            let again = shape.clip_offset(&placement, HALF_WIDTH).unwrap();
            assert!((again[0] - placement.offset[0]).abs() < 1e-12);
            assert!((again[1] - placement.offset[1]).abs() < 1e-12);
            let raw = ShapePlacement {
                offset: [rng.random_range(-1.4..1.4), rng.random_range(-1.4..1.4)],
                ..placement
            };
            if shape.clip_offset(&raw, HALF_WIDTH).unwrap() != raw.offset {
                clipped += 1;
            }
        }
        println!("{}: {clipped} of 1000 random offsets clipped", shape.name);
    }
}

#[test]
fn placement_that_cannot_fit_is_an_error() {
    let shape = Shape::load(shipped("star")).unwrap();
    let too_big = ShapePlacement {
        scale: 3.0,
        ..ShapePlacement::default()
    };
    let err = shape.clip_offset(&too_big, HALF_WIDTH).unwrap_err();
    assert!(err.to_string().contains("does not fit"), "{err}");
    let nan = ShapePlacement {
        rotation: f64::NAN,
        ..ShapePlacement::default()
    };
    assert!(shape.clip_offset(&nan, HALF_WIDTH).is_err());
}

#[test]
fn placed_shape_transforms_cells() {
    let shape = Shape::new("two", vec![[1.0, 0.0], [2.0, 0.0]], 1.0).unwrap();
    let placed = shape.placed(&ShapePlacement {
        scale: 0.5,
        rotation: std::f64::consts::FRAC_PI_2,
        offset: [1.0, 1.0],
    });
    assert!((placed.l_cell() - 0.5).abs() < 1e-12);
    let c = placed.cells();
    assert!((c[0][0] - 1.0).abs() < 1e-12 && (c[0][1] - 1.5).abs() < 1e-12);
    assert!((c[1][0] - 1.0).abs() < 1e-12 && (c[1][1] - 2.0).abs() < 1e-12);
}

#[test]
fn queries_agree_with_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for shape in all_shapes() {
        for _ in 0..5 {
            let placement = shape.random_placement(&mut rng, HALF_WIDTH).unwrap();
            let placed = shape.placed(&placement);
            let cells = placed.cells();
            let r_in = placed.l_cell() * std::f64::consts::SQRT_2 / 2.0;
            for q in 0..2000 {
                // Mostly arena points, some far outside, some right next to cells.
                let p = if q % 10 == 0 {
                    [rng.random_range(-8.0..8.0), rng.random_range(-8.0..8.0)]
                } else if q % 3 == 0 {
                    let c = cells[rng.random_range(0..cells.len())];
                    [
                        c[0] + rng.random_range(-0.08..0.08),
                        c[1] + rng.random_range(-0.08..0.08),
                    ]
                } else {
                    [
                        rng.random_range(-HALF_WIDTH..HALF_WIDTH),
                        rng.random_range(-HALF_WIDTH..HALF_WIDTH),
                    ]
                };
                let brute = cells
                    .iter()
                    .map(|c| (c[0] - p[0]).hypot(c[1] - p[1]))
                    .fold(f64::INFINITY, f64::min);
                let (i, d) = placed.nearest_cell(p);
                assert!(
                    (d - brute).abs() < 1e-12,
                    "{}: {d} vs {brute} at {p:?}",
                    shape.name
                );
                let c = cells[i];
                assert!(((c[0] - p[0]).hypot(c[1] - p[1]) - d).abs() < 1e-12);
                assert_eq!(
                    placed.is_inside(p),
                    brute <= r_in,
                    "{} at {p:?}",
                    shape.name
                );

                let radius = 0.4;
                let mut found = 0usize;
                placed.for_each_cell_within(p, radius, |j, dj| {
                    let c = cells[j];
                    assert!(((c[0] - p[0]).hypot(c[1] - p[1]) - dj).abs() < 1e-12);
                    found += 1;
                });
                let expected = cells
                    .iter()
                    .filter(|c| (c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2) <= radius * radius)
                    .count();
                assert_eq!(found, expected, "{} at {p:?}", shape.name);
            }
        }
    }
}

#[test]
fn outline_has_the_perimeter_of_the_union() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for shape in all_shapes() {
        let placement = shape.random_placement(&mut rng, HALF_WIDTH).unwrap();
        let placed = shape.placed(&placement);
        let l = placed.l_cell();
        let local: Vec<[f64; 2]> = shape.cells.clone();
        let exposed: usize = local
            .iter()
            .map(|c| {
                [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]
                    .iter()
                    .filter(|d| {
                        !local.iter().any(|e| {
                            (e[0] - c[0] - d[0] * shape.l_cell).abs() < 1e-6
                                && (e[1] - c[1] - d[1] * shape.l_cell).abs() < 1e-6
                        })
                    })
                    .count()
            })
            .sum();
        let segments = placed.outline();
        let length: f64 = segments
            .iter()
            .map(|s| (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]))
            .sum();
        assert!(
            (length - exposed as f64 * l).abs() < 1e-6,
            "{}: outline {length} vs {}",
            shape.name,
            exposed as f64 * l
        );
        assert!(
            segments.len() < exposed,
            "{}: collinear edges not merged",
            shape.name
        );
        // Every segment end lies on the boundary: within half a cell diagonal of some cell centre.
        for s in &segments {
            for p in s {
                let (_, d) = placed.nearest_cell(*p);
                assert!(
                    d <= l * 0.7072,
                    "{}: outline point {p:?} far from the cells",
                    shape.name
                );
            }
        }
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn hole_excludes_its_cells() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        dir.path(),
        "frame.toml",
        "height_m = 36.0\ncells_tall = 36\nouter = [[0, 0], [36, 0], [36, 36], [0, 36]]\n\
         holes = [[[12, 12], [24, 12], [24, 24], [12, 24]]]\n",
    );
    let shape = Shape::load(&path).unwrap();
    assert_eq!(shape.name, "frame");
    assert!((shape.l_cell - 1.0).abs() < 1e-12);
    assert_eq!(shape.cells.len(), 36 * 36 - 12 * 12);
    for c in &shape.cells {
        assert!(
            !(c[0].abs() < 6.0 && c[1].abs() < 6.0),
            "cell {c:?} in the hole"
        );
    }
    // A hole off the grid lines takes every cell it touches.
    let path = write(
        dir.path(),
        "frame2.toml",
        "name = \"frame two\"\nheight_m = 36.0\nouter = [[0, 0], [36, 0], [36, 36], [0, 36]]\n\
         holes = [[[12.5, 12.5], [23.5, 12.5], [23.5, 23.5], [12.5, 23.5]]]\n",
    );
    let shape = Shape::load(&path).unwrap();
    assert_eq!(shape.name, "frame two");
    assert_eq!(shape.cells.len(), 36 * 36 - 12 * 12);
    let placed = shape.placed(&ShapePlacement::default());
    assert!(!placed.is_inside([0.0, 0.0]));
    assert!(placed.is_inside([10.0, 10.0]));
}

fn error_of(path: &Path) -> String {
    Shape::load(path).unwrap_err().to_string()
}

#[test]
fn bad_inputs_name_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let shown = |p: &Path| p.display().to_string();

    let missing = d.join("missing.toml");
    let e = error_of(&missing);
    assert!(e.contains(&shown(&missing)), "{e}");
    let missing_png = d.join("missing.png");
    assert!(error_of(&missing_png).contains(&shown(&missing_png)));

    let p = write(
        d,
        "unknown.toml",
        "outer = [[0, 0], [1, 0], [0, 1]]\ncolour = \"red\"\n",
    );
    let e = error_of(&p);
    assert!(e.contains(&shown(&p)) && e.contains("colour"), "{e}");

    let p = write(d, "nan.toml", "outer = [[0, 0], [1, 0], [nan, 1]]\n");
    let e = error_of(&p);
    assert!(
        e.contains(&shown(&p)) && e.contains("outer[2]") && e.contains("finite"),
        "{e}"
    );

    let p = write(
        d,
        "nanhole.toml",
        "outer = [[0, 0], [1, 0], [0, 1]]\nholes = [[[0.1, 0.1], [inf, 0.1], [0.1, 0.2]]]\n",
    );
    let e = error_of(&p);
    assert!(e.contains("holes[0][1]"), "{e}");

    let p = write(d, "type.toml", "outer = [[0, 0], [1, 0], [\"a\", 1]]\n");
    let e = error_of(&p);
    assert!(e.contains(&shown(&p)) && e.contains("outer"), "{e}");

    let p = write(d, "nouter.toml", "name = \"x\"\n");
    let e = error_of(&p);
    assert!(e.contains("outer") && e.contains("missing"), "{e}");

    let p = write(d, "line.toml", "outer = [[0, 0], [1, 1], [2, 2]]\n");
    let e = error_of(&p);
    assert!(e.contains("outer") && e.contains("degenerate"), "{e}");

    let p = write(d, "two.toml", "outer = [[0, 0], [1, 1], [0, 0]]\n");
    assert!(error_of(&p).contains("degenerate"));

    let p = write(
        d,
        "bowtie.toml",
        "outer = [[0, 0], [2, 2], [2, 0], [0, 1]]\n",
    );
    let e = error_of(&p);
    assert!(e.contains("cross"), "{e}");

    let p = write(
        d,
        "height.toml",
        "height_m = -1\nouter = [[0, 0], [1, 0], [0, 1]]\n",
    );
    assert!(error_of(&p).contains("height_m"));

    let p = write(
        d,
        "cells.toml",
        "cells_tall = 0\nouter = [[0, 0], [1, 0], [0, 1]]\n",
    );
    assert!(error_of(&p).contains("cells_tall"));

    let p = write(d, "syntax.toml", "outer = [[0, 0], [1, 0]\n");
    assert!(error_of(&p).contains(&shown(&p)));

    let p = write(
        d,
        "thin.toml",
        "cells_tall = 2\nouter = [[0, 0], [0.01, 0], [0.01, 1], [0, 1]]\n",
    );
    assert!(error_of(&p).contains("narrower"), "{}", error_of(&p));

    let p = write(d, "shape.svg", "<svg/>");
    assert!(error_of(&p).contains("extension"));

    let p = write(d, "text.png", "not an image at all");
    let e = error_of(&p);
    assert!(e.contains(&shown(&p)) && e.contains("PNG"), "{e}");

    let white = d.join("white.png");
    image::GrayImage::from_pixel(100, 100, image::Luma([255u8]))
        .save(&white)
        .unwrap();
    let e = error_of(&white);
    assert!(
        e.contains(&shown(&white)) && e.contains("no black pixels"),
        "{e}"
    );

    let dot = d.join("dot.png");
    let mut img = image::GrayImage::from_pixel(200, 200, image::Luma([255u8]));
    for y in 50..60 {
        for x in 50..60 {
            img.put_pixel(x, y, image::Luma([0u8]));
        }
    }
    img.save(&dot).unwrap();
    let e = error_of(&dot);
    assert!(e.contains("smaller than one cell"), "{e}");

    // A ring of black thinner than a cell: big enough, but no cell is entirely black.
    let ring = d.join("ring.png");
    let mut img = image::GrayImage::from_pixel(200, 200, image::Luma([255u8]));
    for y in 20..180u32 {
        for x in 20..180u32 {
            if !(30..170).contains(&x) || !(30..170).contains(&y) {
                img.put_pixel(x, y, image::Luma([0u8]));
            }
        }
    }
    img.save(&ring).unwrap();
    let e = error_of(&ring);
    assert!(e.contains("entirely black"), "{e}");

    let p = reference("1.png");
    let e = Shape::from_png(
        &p,
        PngOptions {
            cell_px: 0,
            ..PngOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("cell_px"), "{e}");
}

#[test]
fn black_square_png_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("square.png");
    // A 360 x 180 black rectangle on white, offset so that the crop matters: 10 x 5 cells.
    let mut img = image::RgbImage::from_pixel(500, 300, image::Rgb([250, 250, 250]));
    for y in 40..220 {
        for x in 70..430 {
            img.put_pixel(x, y, image::Rgb([5, 5, 5]));
        }
    }
    img.save(&path).unwrap();
    let shape = Shape::load(&path).unwrap();
    assert_eq!(shape.cells.len(), 50);
    // 5 rows: 4 spacings over 2.2 m.
    let l = 2.2 / 4.0;
    assert!((shape.l_cell - l).abs() < 1e-12);
    let e = extent(&shape);
    assert!((e[1] - e[0] - 10.0 * l).abs() < 1e-9 && (e[3] - e[2] - 5.0 * l).abs() < 1e-9);
}

#[test]
fn r_avoid_follows_the_reference_formula() {
    let shape = Shape::load(reference("1.png")).unwrap();
    let n = shape.cells.len() as f64;
    let expected =
        ((4.0 * n / (30.0 * std::f64::consts::PI)).sqrt() * shape.l_cell * 100.0).round() / 100.0;
    assert_eq!(shape.r_avoid(30), expected);
    assert!(
        (0.24..=0.31).contains(&shape.r_avoid(30)),
        "{}",
        shape.r_avoid(30)
    );
}

#[test]
fn hand_made_shapes_are_checked_and_never_hang() {
    assert!(Shape::new("none", vec![], 0.1).is_err());
    assert!(Shape::new("nan", vec![[f64::NAN, 0.0]], 0.1).is_err());
    assert!(Shape::new("l", vec![[0.0, 0.0]], 0.0).is_err());
    let shape = Shape::new("one", vec![[0.0, 0.0]], 0.1).unwrap();
    // Nonsense placements give nonsense answers, but neither panic nor hang.
    for scale in [f64::NAN, 0.0, -1.0, 1e300] {
        let placed = shape.placed(&ShapePlacement {
            scale,
            ..ShapePlacement::default()
        });
        let _ = placed.nearest_cell([0.5, 0.5]);
        let _ = placed.is_inside([f64::NAN, 0.0]);
        placed.for_each_cell_within([0.0, 0.0], f64::NAN, |_, _| {});
        let _ = placed.outline();
    }
    let placed = shape.placed(&ShapePlacement::default());
    assert_eq!(placed.nearest_cell([0.3, 0.4]), (0, 0.5));
    assert!(placed.is_inside([0.0, 0.07]));
    assert!(!placed.is_inside([0.0, 0.08]));
}
