# rl-zoo3 hyperparameters for usm-gym, also read by `usm-gym train --algo sac`.
# python -m rl_zoo3.train --algo sac --env usm_gym/TrackResidual-v1 --gym-packages usm_gym \
#   --conf-file "$(usm-gym hyperparams sac)"
# The schedule is an SB3 callback in rl-zoo3's format (agents.schedules): the actor takes no
# gradient for 10k steps while the critic learns (the gate stays at the base). The shipped
# agent trained on held decisions with overrides of this section (its model card: gamma 0.98,
# learning_starts 1000, train_freq 1, ActorWarmup 2000, env kwarg decision_steps=10); the wrench
# recipe of an earlier agent: log_std_init=-2.0, ActorWarmup 30000 and ResidualRamp 100000.
usm_gym/TrackResidual-v1:
  n_envs: 1
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False, 'clip_obs': 10.0}"
  learning_starts: 5000
  buffer_size: 300000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  learning_rate: !!float 3e-4
  train_freq: 4
  gradient_steps: 1
  ent_coef: 'auto_0.01'
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=[256, 256])"
  callback:
    - agents.schedules.ActorWarmup: {steps: 10000}

# The same settings for the other envs (one section per env id, as rl-zoo3 reads them),
# without the residual schedules.
usm_gym/Track-v1: &plain
  n_envs: 1
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False, 'clip_obs': 10.0}"
  learning_starts: 5000
  buffer_size: 200000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  learning_rate: !!float 3e-4
  train_freq: 4
  gradient_steps: 1
  ent_coef: 'auto_0.01'
  policy_kwargs: "dict(log_std_init=-3.0, net_arch=[128, 128])"
usm_gym/Reach-v1:
  <<: *plain
usm_gym/PoseTrack-v1:
  <<: *plain
