# task_allocation with 3 robots, 10 tasks, 10 boxes, each robot seeing a 64 x 64 RGB crop 1.0 wide
# centred on it: the paper's CNN policy (3 conv layers of [8, 8, 8], kernel 3, strides 2, 2, 1,
# tanh; a 16-unit layer; mean and std per axis) trained with MAPPO: a critic CNN of the same
# shape (its own weights) encodes every robot's image and each robot's value reads its own code and
# the team's pooled one.
name: ta_cnn_mappo
seed: 0
device: cpu
threads: 1
task:
  name: task_allocation
  n_agents: 3
  num_envs: 64
  topology: full
  options:
    shared_reward: false
    image_obs: true
    image_size: 64
    image_fov: 1.0
model:
  name: actor_critic
  options:
    actor: {backbone: cnn, channels: [8, 8, 8], kernel: 3}
    critic: null   # a CNN of the actor's shape, with its own weights
    critic_mode: mappo
    head: {state_std: true, log_std_init: -0.5, min_log_std: -3.0, max_log_std: 0.5}
    value_hidden: [32]
learner:
  name: ppo
  options:
    rollout_steps: 50
    epochs: 8
    minibatch_size: 800
    lr: 0.0003
    gamma: 0.99
    gae_lambda: 0.95
    clip: 0.2
    entropy_coef: 0.0
    reward_scale: 0.05
train:
  total_transitions: 640000
  log_every: 16000
  checkpoint_every: 64000
