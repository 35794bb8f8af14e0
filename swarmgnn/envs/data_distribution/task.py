"""`data_distribution`: the registered task — its options and the env they build."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from swarmgnn.core.components import TaskConfig
from swarmgnn.core.config import setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.envs.data_distribution.env import FLOCKING_SOURCES, MOBILITY, PROTOCOLS, REWARDS, DataDistributionEnv
from swarmgnn.envs.data_distribution.radio import Radio
from swarmgnn.envs.spec import refuse_entity_graph_settings

# Every robot holds an entry per teammate: B x N^2 entries of 7 float32 (5.6 GB at this bound).
MAX_BUFFER_ENTRIES = 200_000_000


@dataclass
class DataDistributionTask(TaskConfig):
    """Options of the `data_distribution` task (see `DataDistributionEnv`).

    - `power`: transmit power as a fraction of full power; full power passes `min_sinr_db` at
      `full_power_range` metres over the noise alone (about 39 dBm for 250 m). The original's
      variants are ranges of 200, 250, 500, 750 and 1000 m, i.e. power fractions 0.64, 1, 4, 9, 16.
    - `power_levels`: fractions a robot chooses among at every step (null: `power` only).
    - `protocol`: two_way (request and answer, one time unit a step) or push (one-way, half a unit).
    - `mobility`: stationary, random_walk or flocking (alignment with the buffered velocities, or
      with the true velocities of the neighbours within `connect_range`: `flocking_source`).
    - `reward`: aoi (age of information) or variance (velocity variance, flocking).
    - `credit_range`: null (the original: every robot gets the team's reward) or metres: robot i's
      reward is the mean of its neighbours' own costs within that range (0: its own buffer's AoI).
    - `difference_reward`: robot i's reward is the AoI its own action removed this step: the step
      replayed with i silent against the step taken (`replay.py`; a difference reward, AoI only).
    - `candidate_range`: null (the original: robot i may address every teammate) or metres: robot i
      may address only the teammates its buffer places within that distance, and those it has never
      heard of; the others keep their slots, blocked (`GraphBatch.blocked`).
    """

    name: ClassVar[str] = "data_distribution"
    description: ClassVar[str] = "robots choose whom to exchange buffers with over an interfering radio (AoI)"
    action_type: ClassVar[str] = "edge_choice"
    baselines: ClassVar[tuple[str, ...]] = ("idle", "round_robin", "mst", "random_flooding")
    normalizing_expert: ClassVar[str] = "mst"
    spec_defaults: ClassVar[dict[str, Any]] = {"n_agents": 40, "max_steps": 500}

    power: float = setting(1.0, "transmit power, a fraction of full power", gt=0, le=10_000)
    power_levels: tuple[float, ...] | None = setting(None, "power fractions chosen per step (null: power only)", gt=0)
    protocol: str = setting("two_way", "two_way (request and answer) or push (one-way)", choices=PROTOCOLS)
    eavesdropping: bool = setting(True, "silent robots receive what passes the SINR test at them")
    half_duplex: bool = setting(False, "a transmitting robot cannot receive")
    mobility: str = setting("stationary", "stationary, random_walk or flocking", choices=MOBILITY)
    max_speed: float = setting(3.0, "m/s, the velocity bound of mobile and flocking robots", ge=0, le=1_000)
    connect_range: float = setting(250.0, "m, starts are redrawn until this disc graph is connected", gt=0)
    flocking_source: str = setting(
        "buffer", "flocking aligns with the buffered velocities, or the true neighbours'", choices=FLOCKING_SOURCES
    )
    reward: str = setting("aoi", "aoi (age of information) or variance (velocity variance)", choices=REWARDS)
    credit_range: float | None = setting(
        None, "m: each robot's reward is its neighbourhood's mean cost (null: the team's)", ge=0, le=1e9
    )
    difference_reward: bool = setting(False, "each robot's reward: the AoI its own action removed this step")
    candidate_range: float | None = setting(
        None, "m: a robot addresses only teammates its buffer places this near (null: every one)", gt=0, le=1e9
    )
    min_sinr_db: float = setting(1.0, "dB a reception needs (> 0: one sender per receiver)", gt=0, le=60)
    noise_dbm: float = setting(-50.0, "dBm of the receiver noise", ge=-200, le=100)
    frequency_ghz: float = setting(2.4, "carrier frequency, GHz", gt=0, le=1_000)
    path_loss_exponent: float = setting(2.0, "path-loss exponent", gt=0, le=10)
    full_power_range: float = setting(250.0, "m at which full power meets min_sinr_db over the noise", gt=0)

    def check(self, path: str) -> None:
        if self.power_levels is not None and not self.power_levels:
            raise ConfigError(f"{path}.power_levels", "needs at least one fraction, or null")

    def check_task(self, spec: Any, path: str) -> None:
        refuse_entity_graph_settings(spec, path, "data_distribution (its graphs are buffers)")
        if spec.n_agents < 2:
            raise ConfigError(f"{path}.n_agents", f"needs at least 2 robots, got {spec.n_agents}")
        entries = spec.num_envs * spec.n_agents**2
        if entries > MAX_BUFFER_ENTRIES:
            raise ConfigError(
                f"{path}.n_agents",
                f"num_envs x n_agents^2 = {entries:,} buffer entries (7 numbers each); "
                f"allowed: at most {MAX_BUFFER_ENTRIES:,}",
            )
        if self.difference_reward and (self.reward != "aoi" or self.credit_range is not None):
            raise ConfigError(
                f"{path}.options.difference_reward", "needs reward: aoi and no credit_range (it is its own credit)"
            )
        if self.reward == "variance" and self.mobility == "stationary":
            raise ConfigError(
                f"{path}.options.reward", "variance needs moving robots; set mobility: flocking or random_walk"
            )

    def radio(self) -> Radio:
        return Radio(
            frequency_ghz=self.frequency_ghz,
            noise_dbm=self.noise_dbm,
            path_loss_exponent=self.path_loss_exponent,
            min_sinr_db=self.min_sinr_db,
            full_power_range=self.full_power_range,
        )

    def build(self, spec: Any, device: str, seed: int) -> DataDistributionEnv:
        return DataDistributionEnv(
            num_envs=spec.num_envs,
            n_agents=spec.n_agents,
            device=device,
            seed=seed,
            max_steps=spec.max_steps,
            radio=self.radio(),
            power=self.power,
            power_levels=self.power_levels,
            protocol=self.protocol,
            eavesdropping=self.eavesdropping,
            half_duplex=self.half_duplex,
            mobility=self.mobility,
            max_speed=self.max_speed,
            connect_range=self.connect_range,
            reward=self.reward,
            flocking_source=self.flocking_source,
            credit_range=self.credit_range,
            difference_reward=self.difference_reward,
            candidate_range=self.candidate_range,
        )
