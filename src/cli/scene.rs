//! `vibrobox scene`: the default scene, or a scene file resolved and validated.

use super::common::*;
use anyhow::Result;
use clap::Args;
use vibrobox::model::scene::DEFAULT_SCENE_TOML;

#[derive(Args)]
pub(crate) struct SceneArgs {
    /// Print the built-in default scene, with comments.
    #[arg(long, conflicts_with_all = ["scene", "sets"])]
    pub(crate) default: bool,
    #[command(flatten)]
    pub(crate) input: SceneInput,
}

pub(crate) fn scene_cmd(args: SceneArgs) -> Result<()> {
    if args.default || (args.input.scene.is_none() && args.input.sets.is_empty()) {
        print!("{DEFAULT_SCENE_TOML}");
        return Ok(());
    }
    let scene = args.input.load(&[])?;
    println!(
        "# resolved scene: {}",
        describe(&scene).replace('\n', "\n# ")
    );
    print!("{}", scene.to_toml());
    Ok(())
}
