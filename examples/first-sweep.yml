# A first sweep (README, "The first hour"): PPO's learning rate and the residual's scale on
# usm_gym/TrackResidual-v1's thruster residual. Keys and distributions: docs/scaling-out.md.
hyperparameters:
  learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
  n_steps: 512
env_kwargs:
  residual_space: thrusters
  residual_scale: {uniform: [0.1, 0.5]}
