from pettingzoo.test import parallel_api_test

from swarmgnn.envs import make_task
from swarmgnn.envs.pettingzoo import TeamParallelEnv


def test_parallel_api_and_stepping():
    env = TeamParallelEnv(make_task("obstacle_avoidance", num_envs=1, n_agents=3, seed=0, max_steps=20))
    parallel_api_test(env, num_cycles=25)
    obs, _ = env.reset(seed=1)
    assert set(obs) == {"agent_0", "agent_1", "agent_2"} and obs["agent_0"].dtype.name == "float32"
    for _ in range(20):
        obs, rewards, terms, truncs, _ = env.step({a: env.action_space(a).sample() for a in env.agents})
    assert all(truncs.values()) and not any(terms.values()) and env.agents == []
