"""The Gymnasium adapter is the library's cart-pole behind CartPole-v1's interface."""

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest
import torch

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from slvsc_torch.envs import ENV_ID, CartPoleEnv  # noqa: E402
from slvsc_torch.plants import THETA_LIMIT, Y_LIMIT, CartPole  # noqa: E402


def test_env_checker_passes_without_a_warning():
    # check_env raises on a broken API and warns on a doubtful one; neither may happen
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for env in (CartPoleEnv(), CartPoleEnv(equations="florian", integrator="rk4")):
            assert check_env(env, skip_render_check=True) is None
    assert [f"{w.category.__name__}: {w.message}" for w in caught] == []


def test_registered_id_has_cartpole_v1_time_limit():
    env = gymnasium.make(ENV_ID)
    assert env.spec.max_episode_steps == 500
    assert isinstance(env.unwrapped, CartPoleEnv)
    assert env.unwrapped.plant.mu_c > 0  # the paper's cart-pole has friction by default
    env = gymnasium.make(ENV_ID, max_episode_steps=3, mu_c=0.0)
    env.reset(seed=0)
    assert env.unwrapped.plant.mu_c == 0.0
    outcomes = [env.step(1)[2:4] for _ in range(3)]
    assert outcomes == [(False, False), (False, False), (False, True)]


@pytest.mark.parametrize("kwargs", [{}, {"equations": "printed", "mu_c": 0.01, "integrator": "rk4"}])
def test_step_equals_plant_step_on_the_same_state(kwargs):
    env = CartPoleEnv(**kwargs)
    plant = CartPole(**kwargs)
    env.reset(seed=1, options={"state": [0.05, -0.3, 0.4, 0.7]})
    for action in (1, 0, 0, 1, 1):
        x = torch.from_numpy(env.state.copy())
        obs, reward, terminated, truncated, _ = env.step(action)
        force = plant.force_mag if action == 1 else -plant.force_mag
        expected = plant.step(x, torch.tensor([force], dtype=torch.float64))
        assert env.state.dtype == np.float64
        assert torch.equal(torch.from_numpy(env.state), expected)
        assert obs.dtype == np.float32 and np.array_equal(obs, expected.numpy().astype(np.float32))
        assert (reward, terminated, truncated) == (1.0, False, False)


@pytest.mark.parametrize(
    ("index", "limit"), [(0, THETA_LIMIT), (0, -THETA_LIMIT), (1, Y_LIMIT), (1, -Y_LIMIT)]
)
def test_terminates_exactly_beyond_the_limits(index, limit):
    # Euler with zero velocities leaves the positions unchanged, so the step lands on the given value.
    env = CartPoleEnv()
    for value, expected in ((limit, False), (np.nextafter(limit, math.copysign(np.inf, limit)), True)):
        state = np.zeros(4)
        state[index] = value
        env.reset(options={"state": state})
        obs, reward, terminated, truncated, _ = env.step(0)
        assert env.state[index] == value
        assert terminated is expected and reward == 1.0 and not truncated


def test_reward_is_zero_after_termination():
    env = CartPoleEnv()
    env.reset(options={"state": [0.3, 0.0, 0.0, 0.0]})
    assert env.step(0)[1:3] == (1.0, True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert env.step(0)[1:3] == (0.0, True)


def test_seeded_resets_are_reproducible_protocol_starts():
    env_a, env_b = CartPoleEnv(), CartPoleEnv()
    obs_a, _ = env_a.reset(seed=7)
    obs_b, _ = env_b.reset(seed=7)
    assert np.array_equal(obs_a, obs_b)
    for action in (1, 0, 1, 1, 0):
        assert np.array_equal(env_a.step(action)[0], env_b.step(action)[0])
    starts = np.array([env_a.reset(seed=s)[0] for s in range(50)])
    assert np.all(np.abs(starts[:, 0]) <= 0.1) and np.all(starts[:, 1:] == 0)
    assert len(np.unique(starts[:, 0])) == 50
    wide = CartPoleEnv(init_half_width=[0.05, 0.5, 0.0, 0.0]).reset(seed=3)[0]
    assert abs(wide[0]) <= 0.05 and 0 < abs(wide[1]) <= 0.5


def test_bad_arguments_fail_with_clear_errors():
    with pytest.raises(ValueError, match="init_half_width"):
        CartPoleEnv(init_half_width=[0.5, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="equations"):
        CartPoleEnv(equations="nope")
    env = CartPoleEnv()
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(2)


def fresh_interpreter(code: str) -> None:
    """Run ``code`` in a new Python, where nothing imported the env module before."""
    proc = subprocess.run(
        [sys.executable, "-W", "error", "-c", code], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-3000:]


def test_importing_the_envs_package_registers_the_id_for_gymnasium_make():
    fresh_interpreter(
        """
import sys, warnings
import gymnasium, slvsc_torch.envs
from gymnasium.utils.env_checker import check_env
assert "slvsc_torch.envs.gym_cartpole" not in sys.modules  # registration names the entry point only
assert "slvsc_torch.envs.plant_env" not in sys.modules
env = gymnasium.make("slvsc_torch/CartPole-v0")
assert env.spec.max_episode_steps == 500 and type(env.unwrapped).__name__ == "CartPoleEnv"
check_env(env.unwrapped, skip_render_check=True)
with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message=".*is different from the unwrapped version")
    check_env(env, skip_render_check=True)
assert slvsc_torch.envs.register()  # idempotent
"""
    )


def test_stable_baselines3_env_checker_passes_on_the_registered_id():
    pytest.importorskip("stable_baselines3")
    fresh_interpreter(
        """
import gymnasium, slvsc_torch.envs
from stable_baselines3.common.env_checker import check_env
check_env(gymnasium.make("slvsc_torch/CartPole-v0"))
"""
    )


def test_the_envs_package_imports_without_gymnasium_and_registers_nothing():
    fresh_interpreter(
        """
import sys
sys.modules["gymnasium"] = None  # as if not installed: importing it raises ImportError
import slvsc_torch.envs as envs
assert envs.ENV_ID == "slvsc_torch/CartPole-v0" and envs.register() is False
try:
    envs.CartPoleEnv
except ImportError as exc:
    assert "pip install gymnasium" in str(exc)
else:
    raise AssertionError("CartPoleEnv without gymnasium")
try:
    envs.PlantEnv
except ImportError as exc:
    assert "pip install gymnasium" in str(exc)
else:
    raise AssertionError("PlantEnv without gymnasium")
"""
    )


# --- PlantEnv: the adapter reads only the plant's spec ------------------------------------------
from slvsc_torch.envs import PlantEnv, env_id  # noqa: E402
from tests.two_masses import TwoMasses  # noqa: E402


def test_plant_env_of_a_two_actuator_plant_passes_both_env_checkers():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for env in (PlantEnv(TwoMasses()), PlantEnv(TwoMasses, integrator="rk4", m2=1.5)):
            assert check_env(env, skip_render_check=True) is None
            sb3_checker.check_env(env)
    assert [f"{w.category.__name__}: {w.message}" for w in caught] == []
    env = PlantEnv(TwoMasses())
    assert env.observation_space.shape == (4,) and env.observation_space.dtype == np.float32
    assert env.observation_space.high[:2].tolist() == [2.0, 2.0]  # 2x the failure limits
    assert np.all(env.observation_space.high[2:] == np.finfo(np.float32).max)  # no limit


def test_plant_env_actions_are_the_vertices_of_omega_in_product_order():
    env = PlantEnv(TwoMasses())
    assert env.action_space == gymnasium.spaces.Discrete(4)
    assert env.forces.tolist() == [[-2.0, -3.0], [-2.0, 3.0], [2.0, -3.0], [2.0, 3.0]]
    # the applied force of each action: q'' = u from rest at q = 0 with Euler
    for action, force in enumerate(env.forces):
        env.reset(options={"state": [0.0, 0.0, 0.0, 0.0]})
        env.step(action)
        assert env.state.tolist() == [0.0, 0.0, *(env.tau * force).tolist()]
    with pytest.raises(ValueError, match="action"):
        env.step(4)
    assert CartPoleEnv().forces.tolist() == [[-10.0], [10.0]]  # m = 1: 0 is -F, 1 is +F


@pytest.mark.parametrize("kwargs", [{}, {"integrator": "rk4", "b": 0.5, "k": 3.0}])
def test_plant_env_step_equals_plant_step_on_the_same_state(kwargs):
    plant = TwoMasses(**kwargs)
    env = PlantEnv(TwoMasses(**kwargs))
    env.reset(options={"state": [0.2, -0.4, 0.5, -0.1]})
    for action in (3, 0, 1, 2, 2, 1):
        x = torch.from_numpy(env.state.copy())
        obs, reward, terminated, truncated, _ = env.step(action)
        expected = plant.step(x, torch.from_numpy(env.forces[action].copy()))
        assert env.state.dtype == np.float64
        assert torch.equal(torch.from_numpy(env.state), expected)
        assert obs.dtype == np.float32 and np.array_equal(obs, expected.numpy().astype(np.float32))
        assert (reward, terminated, truncated) == (1.0, False, False)


@pytest.mark.parametrize(("index", "limit"), [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)])
def test_plant_env_terminates_exactly_beyond_a_failure_limit(index, limit):
    env = PlantEnv(TwoMasses())
    for value, expected in ((limit, False), (np.nextafter(limit, math.copysign(np.inf, limit)), True)):
        state = np.zeros(4)
        state[index] = value
        env.reset(options={"state": state})
        obs, reward, terminated, truncated, _ = env.step(0)
        assert env.state[index] == value  # Euler from zero velocity leaves the positions as they are
        assert terminated is expected and reward == 1.0 and not truncated
    env.reset(options={"state": [0.0, 0.0, 40.0, -40.0]})  # velocities have no limit
    assert env.step(0)[2] is False
    env.reset(options={"state": [0.0, 0.0, np.nan, 0.0]})
    assert env.step(0)[2] is True


def test_plant_env_starts_seeds_and_truncation_follow_the_spec():
    env_a, env_b = PlantEnv(TwoMasses()), PlantEnv(TwoMasses())
    assert np.array_equal(env_a.reset(seed=5)[0], env_b.reset(seed=5)[0])
    starts = np.array([env_a.reset(seed=s)[0] for s in range(50)])
    assert np.all(np.abs(starts[:, :2]) <= 0.3) and np.all(starts[:, 2:] == 0)
    assert len(np.unique(starts[:, 0])) == 50
    narrow = PlantEnv(TwoMasses(), init_half_width=[0.0, 0.1, 0.0, 0.0]).reset(seed=3)[0]
    assert narrow[0] == 0 and 0 < abs(narrow[1]) <= 0.1
    env = PlantEnv(TwoMasses(), max_episode_steps=2)
    env.reset(seed=0)
    assert [env.step(3)[2:4] for _ in range(2)] == [(False, False), (False, True)]
    with pytest.raises(ValueError, match="init_half_width"):
        PlantEnv(TwoMasses(), init_half_width=[1.5, 0.0, 0.0, 0.0])  # beyond |q1| <= 1
    with pytest.raises(ValueError, match="init_half_width"):
        PlantEnv(TwoMasses(), init_half_width=[0.1, 0.1])
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"state": [0.0, 0.0]})
    with pytest.raises(TypeError, match="instance"):
        PlantEnv(TwoMasses(), k=2.0)


def test_register_gives_every_plants_entry_an_id(monkeypatch):
    import slvsc_torch.envs as envs
    import slvsc_torch.plants as plants

    assert envs.env_ids() == {
        "acrobot": "slvsc_torch/Acrobot-v0",
        "cartpole": ENV_ID,
        "pendulum": "slvsc_torch/Pendulum-v0",
        "triple_link_cartpole": "slvsc_torch/TripleLinkCartPole-v0",
        "two_link_arm": "slvsc_torch/TwoLinkArm-v0",
    }
    assert env_id(CartPole) == ENV_ID
    monkeypatch.setitem(plants.PLANTS, "two_masses", TwoMasses)
    new_id = "slvsc_torch/TwoMasses-v0"
    assert envs.env_ids()["two_masses"] == new_id
    try:
        assert envs.register()
        env = gymnasium.make(new_id, k=2.0)
        assert env.spec.max_episode_steps == 500
        assert type(env.unwrapped) is PlantEnv and isinstance(env.unwrapped.plant, TwoMasses)
        assert env.unwrapped.plant.k == 2.0
        assert env.unwrapped.action_space.n == 4
    finally:
        gymnasium.registry.pop(new_id, None)


@pytest.mark.parametrize(("env_name", "actions"), [("Acrobot", 2), ("TwoLinkArm", 4)])
def test_the_new_plants_ids_pass_the_env_checker(env_name, actions):
    """One action per vertex of Omega: the acrobot's elbow torque, the arm's two joint torques."""
    env = gymnasium.make(f"slvsc_torch/{env_name}-v0")
    assert env.unwrapped.action_space.n == actions
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert check_env(env.unwrapped, skip_render_check=True) is None
    assert [f"{w.category.__name__}: {w.message}" for w in caught] == []
