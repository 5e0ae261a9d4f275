"""An LTL task learned by an off-the-shelf deep-RL library: stable-baselines3's PPO on
ltlrl's product environment.

    python3 -m pip install stable-baselines3    # pulls torch: not part of ltlrl's install
    python3 examples/product_env_sb3.py

``ProductEnv`` observes a ``spaces.Dict`` (the environment's observation, the label, the
automaton state q and the frontier T), which stable-baselines3 takes with
``MultiInputPolicy``. Every action index is valid (ε-jumps beyond the current state's are
wrapped), so plain PPO works; sb3-contrib's ``MaskablePPO`` reads ``env.action_masks()``
instead. PPO discounts every step by one γ, not by the paper's per-step
``info["discount"]``: its objective is close to, not the same as, the paper's. Not run
in CI (torch is heavy); run once by hand (torch 2.13.0 CPU, stable-baselines3 2.x): it
printed "success rate of the greedy policy: 1.00" after 8 minutes on a loaded 2-core
machine.
"""

import gymnasium
from stable_baselines3 import PPO

from ltlrl.envs import ProductEnv

TASK = "F goal & G !hole"  # reach the goal, never fall into a hole


def make_env() -> ProductEnv:
    lake = gymnasium.make("FrozenLake-v1", is_slippery=False)
    return ProductEnv(lake, TASK, max_steps=30)  # labels: the map letters


def success_rate(model: PPO, episodes: int = 20) -> float:
    """Episodes that take an accepting step and never lose the task, greedily."""
    env, wins = make_env(), 0
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        accepted = lost = done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, lost, truncated, info = env.step(int(action))
            accepted |= info["accepting"]
            done = lost or truncated
        wins += accepted and not lost
    return wins / episodes


if __name__ == "__main__":
    model = PPO("MultiInputPolicy", make_env(), gamma=0.99, seed=0, verbose=0)
    model.learn(total_timesteps=50_000)
    print(f"success rate of the greedy policy: {success_rate(model):.2f}")
