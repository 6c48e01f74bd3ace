# rl-zoo3 hyperparameters for usm-gym, also read by `usm-gym train --algo ppo`.
# python -m rl_zoo3.train --algo ppo --env usm_gym/TrackResidual-v1 --gym-packages usm_gym \
#   --conf-file "$(usm-gym hyperparams ppo)"
# A small learning rate and target_kl: with lr 3e-4 and no KL limit the first run's updates had
# approx_kl 0.2-0.4 and clipped 50-64 % of the samples, and the agent did not improve.
usm_gym/TrackResidual-v1: &usm
  n_envs: 2
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0}"
  n_steps: 2048
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  target_kl: 0.02
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(log_std_init=-1.5, net_arch=dict(pi=[128, 128], vf=[128, 128]))"

# The same settings for the other envs (one section per env id, as rl-zoo3 reads them):
# PPO from scratch on Track-v1 is the track-scratch agent.
usm_gym/Track-v1:
  <<: *usm
usm_gym/Reach-v1:
  <<: *usm
usm_gym/PoseTrack-v1:
  <<: *usm
