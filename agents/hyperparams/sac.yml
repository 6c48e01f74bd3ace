# rl-zoo3 hyperparameters for usm-gym, also read by `usm-gym train --algo sac`.
# python -m rl_zoo3.train --algo sac --env usm_gym/TrackResidual-v0 --gym-packages usm_gym \
#   --conf-file "$(usm-gym hyperparams sac)"
usm_gym/TrackResidual-v0: &usm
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

# The same settings for the other envs (one section per env id, as rl-zoo3 reads them):
# PPO from scratch on Track-v0 is the track-scratch agent.
usm_gym/Track-v0:
  <<: *usm
usm_gym/Reach-v0:
  <<: *usm
usm_gym/PoseTrack-v0:
  <<: *usm
