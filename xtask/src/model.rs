//! `cargo xtask model`: placeholder until the model crate lands.
/// Arguments of `cargo xtask model`.
#[derive(clap::Args, Debug)]
pub struct Args {}
/// Run the task.
pub fn run(_args: &Args) -> Result<(), crate::TaskError> {
    Err("model task not written yet".into())
}
