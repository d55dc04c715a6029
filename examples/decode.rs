//! Decode speed of a recording: `decode FILE` (collisions decoded per second, no rebuild).
use vibrobox::record::{reader::Reader, Item};
fn main() {
    let path = std::env::args().nth(1).expect("FILE");
    for _ in 0..3 {
        let t = std::time::Instant::now();
        let mut r = Reader::open(std::path::Path::new(&path)).unwrap();
        let mut n = 0u64;
        while let Some(item) = r.next_item() {
            if let Item::Collisions(b) = item.unwrap() {
                n += b.len() as u64;
            }
        }
        let s = t.elapsed().as_secs_f64();
        println!("{n} collisions in {s:.3} s: {:.1} M/s", n as f64 / s / 1e6);
    }
}
