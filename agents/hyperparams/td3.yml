# rl-zoo3 hyperparameters for usm-gym, also read by `usm-gym train --algo td3`.
# python -m rl_zoo3.train --algo td3 --env usm_gym/TrackResidual-v1 --gym-packages usm_gym \
#   --conf-file "$(usm-gym hyperparams td3)"
usm_gym/TrackResidual-v1: &usm
  n_envs: 1
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False, 'clip_obs': 10.0}"
  learning_starts: 5000
  buffer_size: 200000
  batch_size: 256
  gamma: 0.99
  learning_rate: !!float 3e-4
  train_freq: 4
  gradient_steps: 1
  noise_type: 'normal'
  noise_std: 0.05
  policy_kwargs: "dict(net_arch=[128, 128])"

# The same settings for the other envs (one section per env id, as rl-zoo3 reads them):
# PPO from scratch on Track-v1 is the track-scratch agent.
usm_gym/Track-v1:
  <<: *usm
usm_gym/Reach-v1:
  <<: *usm
usm_gym/PoseTrack-v1:
  <<: *usm
