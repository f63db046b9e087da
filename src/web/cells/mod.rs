//! The page's notebook cells, one per file: each owns its characters and view, steps when the
//! page's clock says so and draws into its canvas (`web/app.js` wires them to the page).

pub mod joystick;
pub mod maze;
pub mod mocap_player;
pub mod mpc_target;
pub mod path_follower;
pub mod policy_run;
pub mod random_walk;
pub mod target_policy;
pub mod value_function;
pub mod variations;
