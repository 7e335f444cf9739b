use spinbench::measure::image::Image;
use spinbench::measure::sphere::{SphereOptions, refine};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let f = spinbench::Frame::load(std::path::Path::new(&a[1]), 0, 0.0).unwrap();
    let img = Image::new(&f);
    let (x, y, r): (f64, f64, f64) = (
        a[2].parse().unwrap(),
        a[3].parse().unwrap(),
        a[4].parse().unwrap(),
    );
    let opts = SphereOptions::default();
    match refine(&img, glam::DVec2::new(x, y), r, &opts) {
        Some(c) => println!(
            "centre {:.3} {:.3} r {:.3} rms {:.3} edge_sigma {:.3} limit {:.3} width {:.3}",
            c.center.x,
            c.center.y,
            c.radius,
            c.rms,
            c.edge_sigma,
            opts.rms_limit(c.edge_sigma, c.edge_width),
            c.edge_width
        ),
        None => println!("none"),
    }
}
