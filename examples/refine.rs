use glam::DVec2;
use spinbench::Frame;
use spinbench::measure::{
    planes::{Image, Luma},
    sphere::{SphereOptions, refine},
};
fn main() {
    let f = Frame::load(std::path::Path::new("/tmp/b1024/frame_00000.png"), 0, 0.0).unwrap();
    let img = Image::new(&f);
    for (c, r) in [
        ((576.5, 546.5), 100.0),
        ((576.5, 546.5), 95.0),
        ((573.0, 540.0), 94.0),
    ] {
        println!(
            "{:?}",
            refine(&img, DVec2::new(c.0, c.1), r, &SphereOptions::default())
        );
    }
    let h = img.half();
    println!(
        "L2 {:?}",
        refine(
            &h,
            DVec2::new(287.75, 272.75),
            50.0,
            &SphereOptions::default()
        )
    );
    let h4 = h.half();
    println!(
        "L4 {:?}",
        refine(
            &h4,
            DVec2::new(143.625, 136.375),
            25.0,
            &SphereOptions::default()
        )
    );
}
