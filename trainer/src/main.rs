//! `trainer`: the command line. Each subcommand's arguments and body live in its module.

use anyhow::Result;
use clap::{Parser, Subcommand};
use trainer::{bench, eval, eval_actions, eval_policy, export, generate, import, train, train_policy};

#[derive(Parser)]
#[command(name = "trainer", about = "Motion VAE trainer: import BVH, train and evaluate models for the playground")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Read BVH files and write one pose dataset (safetensors, see docs/formats.md).
    Import(import::ImportArgs),
    /// Train the MVAE (β-VAE with scheduled sampling). Writes a checkpoint every epoch.
    TrainMvae(train::TrainMvaeArgs),
    /// Train a task policy with PPO on a frozen decoder (paper §5). Writes a checkpoint every update.
    TrainPolicy(train_policy::TrainPolicyArgs),
    /// Evaluate a policy's mean actions against the paper's measures (and the MPC, for Target).
    EvalPolicy(eval_policy::EvalPolicyArgs),
    /// Evaluate a model with random walks against the mocap (foot skate, bone error, divergence, ...).
    EvalMvae(eval::EvalMvaeArgs),
    /// Trigger each action of a model with motion types from random locomotion states (issue 36's measures).
    EvalActions(eval_actions::EvalActionsArgs),
    /// Generate motion with the decoder under a controller (random walk or a task policy) and write it as BVH.
    Generate(generate::GenerateArgs),
    /// Write the page's decoder file from a training checkpoint.
    ExportModel(export::ExportModelArgs),
    /// Write a few clips of a dataset for the page (start poses, playback, reference trajectories).
    ExportClips(export::ExportClipsArgs),
    /// Print native decoder calls/s (batch 1 and 200) and MPC control steps/s (N = 200, H = 4).
    BenchDecoder(bench::BenchDecoderArgs),
    /// Print PPO throughput: collection, update and end to end (Target, the paper's settings).
    BenchPolicy(bench::BenchPolicyArgs),
    /// Print training throughput (frame-steps of the rollout per second) for some batch sizes.
    BenchTrain(bench::BenchTrainArgs),
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Import(a) => import::run(a),
        Command::TrainMvae(a) => train::run(a),
        Command::TrainPolicy(a) => train_policy::run(a),
        Command::EvalPolicy(a) => eval_policy::run_command(a),
        Command::EvalMvae(a) => eval::run(a),
        Command::EvalActions(a) => eval_actions::run(a),
        Command::Generate(a) => generate::run(a),
        Command::ExportModel(a) => export::model(a),
        Command::ExportClips(a) => export::clips(a),
        Command::BenchDecoder(a) => bench::decoder(a),
        Command::BenchTrain(a) => bench::train(a),
        Command::BenchPolicy(a) => bench::policy(a),
    }
}
