# rl-zoo3 hyperparameters for usm-gym, also read by `usm-gym train --algo ars` (sb3-contrib's
# Augmented Random Search: a linear policy on normalised observations, its weights moved along
# the random directions whose mirrored perturbations score best).
# python -m rl_zoo3.train --algo ars --env usm_gym/TrackResidual-v1 --gym-packages usm_gym \
#   --conf-file "$(usm-gym hyperparams ars)"
# The CommonScenarios callback has every candidate of one iteration meet the same episodes
# (common random numbers, agents/scenarios.py); n_eval_episodes of them per candidate.
usm_gym/TrackResidual-v1: &usm
  n_envs: 1
  n_timesteps: 307200
  policy: 'LinearPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False, 'clip_obs': 10.0}"
  n_delta: 8
  n_top: 4
  learning_rate: 0.005
  delta_std: 0.01
  n_eval_episodes: 4
  policy_kwargs: "dict(with_bias=True)"
  callback: agents.scenarios.CommonScenarios

# The same settings for the other envs (one section per env id, as rl-zoo3 reads them).
usm_gym/Track-v1:
  <<: *usm
usm_gym/Reach-v1:
  <<: *usm
usm_gym/PoseTrack-v1:
  <<: *usm
