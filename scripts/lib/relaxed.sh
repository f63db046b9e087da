# Sourced: cargo settings of the relaxed-simd build (the MPC workers' module), shared by the
# trunk hook and the tests. --config joins the flag to .cargo/config.toml's rustflags; its own
# target dir keeps the two builds from invalidating each other.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}/relaxed"
relaxed_config='target.wasm32-unknown-unknown.rustflags = ["-C", "target-feature=+relaxed-simd"]'
