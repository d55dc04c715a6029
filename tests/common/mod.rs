//! Helpers shared by the sweep tests (`tests/sweep.rs`, `tests/slurm.rs`).

use vibrobox::study::sweep::TIMING_COLUMNS;

/// A sweep's `results.csv` without the columns that time the machine (wall seconds,
/// collisions per second): every other cell is a pure function of the recordings.
pub fn physics(csv: &str) -> Vec<Vec<String>> {
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !TIMING_COLUMNS.contains(&header[i]))
        .collect();
    csv.lines()
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| cells[i].to_string()).collect()
        })
        .collect()
}
