//! `glint`: the command-line front end. Thin: it parses arguments, loads scenes through
//! glint-io, calls glint-core, shows progress and writes images.

mod bench;
mod bench_build;
mod bench_files;
mod bench_mesh;
mod bench_plot;
mod bench_rays;
mod bench_scaling;
mod bench_timing;
mod frames;
mod gpu_cmd;
mod info_cmd;
mod progress;
mod render_cmd;
mod trace_cmd;
mod vec_arg;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "glint",
    version,
    about = "glint: a ray tracer you can read, run and question",
    long_about = "glint renders scenes by simulating light, and explains how each pixel got its colour.\n\n\
                  Start with `glint render` (renders the built-in showcase to showcase.png), then\n\
                  `glint trace --origin 0,0,0 --direction 1,0,0 --sphere 3,0,0,1` to see the maths of one ray.\n\
                  The scene format is documented in docs/scene-format.md."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file (or the built-in showcase) to an image.
    Render(render_cmd::RenderArgs),
    /// Explain one ray: a ray against a sphere, step by step, or one pixel of a scene.
    Trace(trace_cmd::TraceArgs),
    /// What a scene holds: objects, triangles, lights, bounds, memory and BVH statistics.
    Info(info_cmd::InfoArgs),
    /// Measure speed (not a test): rays per second on a scene.
    Bench(bench::BenchArgs),
    #[command(about = "Convert any scene glint reads to one it writes (--help lists the formats)", long_about = glint_io::formats::convert_help())]
    Convert(ConvertArgs),
}

#[derive(clap::Args, Debug)]
struct ConvertArgs {
    /// The scene to read.
    input: std::path::PathBuf,
    /// The scene to write (a glint .toml); meshes and images go to a NAME_data/ folder beside it.
    output: std::path::PathBuf,
}

fn convert(a: ConvertArgs) -> Result<(), String> {
    // Refused before the (maybe long) load when the output's format cannot be written.
    let write = glint_io::formats::writer(&a.output).map_err(|e| e.to_string())?;
    let sf = render_cmd::load(Some(&a.input))?;
    let notes = write(&sf, &a.output).map_err(|e| e.to_string())?;
    for n in notes {
        eprintln!("note: {n}");
    }
    eprintln!(
        "wrote {} ({} objects, {} lights, {} triangles)",
        a.output.display(),
        sf.scene.objects.len(),
        sf.scene.lights.len(),
        sf.scene.objects.iter().map(|o| o.shape.triangle_count()).sum::<usize>()
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render_cmd::run(args),
        Command::Trace(args) => trace_cmd::run(args),
        Command::Info(args) => info_cmd::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Convert(args) => convert(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
