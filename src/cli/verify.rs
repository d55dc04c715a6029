//! `vibrobox verify`: re-run a recording's scene and seed with this build and compare.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use vibrobox::model::scene::num;
use vibrobox::study::verify::{verify, VerifyError};

#[derive(Args)]
pub(crate) struct VerifyArgs {
    /// The recording (.mcap).
    pub(crate) file: PathBuf,
    /// Print the result as JSON.
    #[arg(long)]
    pub(crate) json: bool,
}

pub(crate) fn verify_cmd(args: VerifyArgs) -> Result<()> {
    let stop = super::interrupt::stop_flag();
    let v = match verify(&args.file, stop) {
        Err(VerifyError::Interrupted) => {
            eprintln!("verify: interrupted; nothing was concluded");
            std::process::exit(super::interrupt::status().unwrap_or(130));
        }
        r => r?,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("file        {}", v.file.display());
        println!("written by  {}", v.file_program);
        println!("this build  {}", v.this_program);
        for n in &v.run_notes {
            println!("note        {n}");
        }
        if v.stopped_early {
            println!(
                "the run was stopped at t = {} s; this build's run was stopped at the same event",
                num(v.end)
            );
        }
        for n in &v.notes {
            println!("note        {n}");
        }
        println!(
            "compared    {} collisions in {} batches, {} snapshots, {} /stats records, {} checkpoints (t ≤ {} s)",
            v.collisions,
            v.collision_messages,
            v.snapshots,
            v.stats,
            v.checkpoints,
            num(v.end)
        );
        match &v.difference {
            None => println!(
                "VERIFIED{}: every message equals this build's run of the recorded scene and \
                 seed (collision times and snapshots bit for bit)",
                if v.cut {
                    format!(" up to t = {} s (the file holds no more)", num(v.end))
                } else {
                    String::new()
                }
            ),
            Some(d) => {
                let mut at = format!("message {}", d.message);
                if let Some(c) = d.collision {
                    at.push_str(&format!(", collision {c}"));
                }
                if let Some(t) = d.time {
                    at.push_str(&format!(", t = {t:e} s"));
                }
                println!("DIFFERS at {at}: {}", d.what);
                if v.file_program != v.this_program {
                    println!(
                        "            the file was written by another build ({}): a change of its \
                         numerics or rules explains a difference",
                        v.file_program
                    );
                }
            }
        }
    }
    if !v.verified {
        std::process::exit(1);
    }
    Ok(())
}
