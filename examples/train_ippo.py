"""Train CoCo-coverage policies with TorchRL: IPPO (or MAPPO with ``--mappo``) through
TorchRL's ``PettingZooWrapper`` on ``coco_coverage_v0``.

    pip install -e '.[rl]'
    python examples/train_ippo.py --iterations 50          # a real run: minutes to hours
    python examples/train_ippo.py --iterations 2 --quick   # the CI smoke run: seconds

Every UAV runs the same policy (shared parameters) on its own flattened observation and picks
one of the 49 accelerations of the game's grid; the critic sees the same observation (IPPO) or
every UAV's (MAPPO, a centralised critic). The reward is each UAV's CoCo payoff ``M_i``.
Nothing here is tuned: the smoke run proves the wiring, not a learning result.
"""

from __future__ import annotations

import argparse
import time


def train(iterations: int = 2, frames_per_batch: int = 120, uavs: int = 3,
          duration: float = 10.0, mappo: bool = False, epochs: int = 2,
          minibatch_size: int = 60, lr: float = 3e-4, seed: int = 0,
          log=print) -> list[dict]:
    """Run ``iterations`` rounds of collect-then-update; returns one dict per round
    (``iteration``, ``frames``, ``mean_reward``, ``loss``, ``seconds``).

    ``frames_per_batch`` counts environment steps (stages) per round; an episode has
    ``duration`` of them (1 s stages).
    """
    import torch
    from tensordict.nn import TensorDictModule
    from torch.distributions import Categorical
    from torchrl.collectors import Collector
    from torchrl.data import LazyTensorStorage, ReplayBuffer, SamplerWithoutReplacement
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from torchrl.modules import MultiAgentMLP, ProbabilisticActor
    from torchrl.objectives import IPPOLoss, MAPPOLoss, ValueEstimators

    from cocogames.env import parallel_env

    torch.manual_seed(seed)
    env = PettingZooWrapper(parallel_env(uavs=uavs, duration=duration, seed=seed, flatten=True,
                                         expert=False, reward="payoff"),
                            categorical_actions=True, seed=seed)
    group = next(iter(env.group_map))                   # "uav": every UAV in one group
    n_agents = len(env.group_map[group])
    obs_dim = env.observation_spec[group, "observation"].shape[-1]
    n_actions = env.full_action_spec[group, "action"].space.n

    def mlp(n_out, centralized):
        return MultiAgentMLP(obs_dim, n_out, n_agents, centralized=centralized,
                             share_params=True, depth=2, num_cells=64,
                             activation_class=torch.nn.Tanh)

    actor = ProbabilisticActor(
        TensorDictModule(mlp(n_actions, False), in_keys=[(group, "observation")],
                         out_keys=[(group, "logits")]),
        spec=env.full_action_spec[group, "action"], in_keys=[(group, "logits")],
        out_keys=[(group, "action")], distribution_class=Categorical, return_log_prob=True,
        log_prob_key=(group, "sample_log_prob"))
    critic = TensorDictModule(mlp(1, mappo), in_keys=[(group, "observation")],
                              out_keys=[(group, "state_value")])
    collector = Collector(env, actor, frames_per_batch=frames_per_batch,
                          total_frames=frames_per_batch * iterations,
                          auto_register_policy_transforms=False)
    buffer = ReplayBuffer(storage=LazyTensorStorage(frames_per_batch),
                          sampler=SamplerWithoutReplacement(), batch_size=minibatch_size)
    loss = (MAPPOLoss if mappo else IPPOLoss)(actor, critic)
    loss.set_keys(reward=(group, "reward"), action=(group, "action"),
                  sample_log_prob=(group, "sample_log_prob"), value=(group, "state_value"),
                  done=(group, "done"), terminated=(group, "terminated"))
    loss.make_value_estimator(ValueEstimators.GAE, gamma=0.99, lmbda=0.95)
    optim = torch.optim.Adam(loss.parameters(), lr)

    history = []
    start = time.perf_counter()
    try:
        for it, batch in enumerate(collector):
            with torch.no_grad():
                loss.value_estimator(batch, params=loss.critic_network_params,
                                     target_params=loss.target_critic_network_params)
            buffer.extend(batch.reshape(-1))
            total = 0.0
            for _ in range(epochs):
                for _ in range(max(1, frames_per_batch // minibatch_size)):
                    parts = loss(buffer.sample())
                    value = parts["loss_objective"] + parts["loss_critic"] + parts["loss_entropy"]
                    optim.zero_grad()
                    value.backward()
                    torch.nn.utils.clip_grad_norm_(loss.parameters(), 1.0)
                    optim.step()
                    total = float(value.detach())
            collector.update_policy_weights_()
            row = {"iteration": it, "frames": int(batch.numel()),
                   "mean_reward": float(batch["next", group, "reward"].mean()),
                   "loss": total, "seconds": time.perf_counter() - start}
            history.append(row)
            log(f"iteration {it}: {row['frames']} stages, mean reward (M_i) "
                f"{row['mean_reward']:.2f} dBm, loss {row['loss']:.3f}, {row['seconds']:.1f} s")
    finally:
        collector.shutdown()
        env.close()
    return history


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--iterations", type=int, default=50)
    p.add_argument("--quick", action="store_true",
                   help="The CI smoke run's sizes: 3 UAVs, 10 s episodes, 60 stages a round.")
    p.add_argument("--mappo", action="store_true", help="A centralised critic (MAPPO).")
    p.add_argument("--uavs", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    if args.quick:
        train(args.iterations, frames_per_batch=60, uavs=3, duration=10.0, mappo=args.mappo,
              epochs=1, minibatch_size=30, seed=args.seed)
    else:
        train(args.iterations, frames_per_batch=400, uavs=args.uavs, duration=40.0,
              mappo=args.mappo, epochs=4, minibatch_size=100, seed=args.seed)


if __name__ == "__main__":
    main()
