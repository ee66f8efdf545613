"""The real Hydra configs compose, and every bad value is refused with one line before any work."""

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from slvsc_torch.config import Config, ConfigError, to_dict, validate

CONF = str(Path(__file__).resolve().parents[1] / "conf")


def composed(overrides=(), name="config"):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(config_name=name, overrides=list(overrides))
    data = OmegaConf.to_container(cfg, resolve=True)
    data.pop("hydra", None)
    return data


def test_default_config_keeps_section_5_2s_settings_but_the_cart_band():
    cfg = validate(composed())
    assert (cfg.gamma, cfg.surface.c0, cfg.plant.tau) == (0.95, 10.0, 0.02)
    assert (cfg.lr_critic, cfg.lr_actor, cfg.learn_s, cfg.plant.force_mag) == (0.03, 0.03, 30.0, 10.0)
    assert cfg.surface.delta == [2.0, 12.0]  # the paper's delta2 = 24 lets the cart drift off


def test_paper_experiment_restores_the_papers_band_and_no_exploration():
    cfg = validate(composed(["+experiment=paper"]))
    assert cfg.surface.delta == [2.0, 24.0] and cfg.actor.explore == 0.0
    assert cfg.gamma == 0.95 and cfg.failure.cost == 20.0 and cfg.actor.update_on_failure


def test_yaml_defaults_agree_with_the_schema_defaults():
    assert validate(composed()) == Config()


GROUPS = [
    (["critic=mlp", "actor=mlp"], {"critic.name": "mlp", "actor.name": "mlp"}),
    (["critic=raw", "actor=raw"], {"critic.name": "raw", "actor.name": "raw"}),
    (["actor=greedy"], {"actor.name": "greedy", "critic.name": "linear"}),
    (["+experiment=paper"], {"critic.name": "raw", "surface.delta": [2.0, 24.0], "failure.cost": 20.0}),
    (["learners=256", "gamma=0.9", "critic=mlp"], {"learners": 256, "gamma": 0.9, "critic.name": "mlp"}),
    (
        ["plant.equations=florian", "plant.integrator=rk4", "plant.substeps=4"],
        {"plant.equations": "florian", "plant.integrator": "rk4", "plant.substeps": 4},
    ),
]


@pytest.mark.parametrize(("overrides", "expected"), GROUPS, ids=[" ".join(o) for o, _ in GROUPS])
def test_config_groups_compose_and_validate(overrides, expected):
    cfg = validate(composed(overrides))
    assert isinstance(cfg, Config) and cfg != Config()
    for dotted, value in expected.items():
        node = cfg
        for part in dotted.split("."):
            node = getattr(node, part)
        assert node == value, dotted


def test_paper_experiment_selects_the_literal_models():
    cfg = validate(composed(["+experiment=paper"]))
    assert (cfg.critic.name, cfg.actor.name, cfg.actor.output) == ("raw", "raw", "bang_bang")


def test_evaluate_config_adds_only_the_checkpoint_field():
    data = composed(name="evaluate")
    assert data.pop("checkpoint") is None
    validate(data)


BAD = [
    ("gamma", 1.0, "gamma"),
    ("gamma", 0.0, "gamma"),
    ("plant.tau", 0.0, "plant.tau"),
    ("surface.c0", -1.0, "surface.c0"),
    ("surface.delta", [2.0, 0.0], "surface.delta[1]"),
    ("surface.delta", [2.0], "surface.delta"),
    ("lr_critic", 0.0, "lr_critic"),
    ("lr_actor", -0.1, "lr_actor"),
    ("learners", 0, "learners"),
    ("learn_s", 0.0, "learn_s"),
    ("plant.integrator", "leapfrog", "plant.integrator"),
    ("plant.name", "acrobot", "plant.name"),
    ("plant.equations", "wrong", "plant.equations"),
    ("critic.name", "transformer", "critic.name"),
    ("actor.name", "ppo", "actor.name"),
    ("actor.output", "sigmoid", "actor.output"),
    ("critic.bellman", "double", "critic.bellman"),
    ("plant.substeps", 0, "plant.substeps"),
    ("device", "tpu", "device"),
    ("eval.episodes", 0, "eval.episodes"),
    ("eval.settle_s", 60.0, "eval.settle_s"),
    ("eval.theta_band", 0.0, "eval.theta_band"),
    ("eval.theta_band", -0.1, "eval.theta_band"),
    ("failure.limits", [0.2, 2.4], "failure.limits"),
    ("init.half_width", [0.1, 0.0, 0.0, -1.0], "init.half_width[3]"),
    ("learners", "many", "learners"),
    ("gamma", "high", "gamma"),
    ("plant.mu_c", -0.1, "plant.mu_c"),
    ("critic.rule", "adam", "critic.rule"),
    ("critic.rls_forget", 1.5, "critic.rls_forget"),
    ("critic.rls_p0", 0.0, "critic.rls_p0"),
    ("critic.replay_batch", 0, "critic.replay_batch"),
    ("actor.loss", "huber", "actor.loss"),
    ("actor.explore", 1.5, "actor.explore"),
    ("threads", 0, "threads"),
]


@pytest.mark.parametrize(("key", "value", "named"), BAD, ids=[f"{k}={v}" for k, v, _ in BAD])
def test_a_bad_value_is_one_line_naming_the_field_the_value_and_what_is_allowed(key, value, named):
    data = to_dict(Config())
    node = data
    *head, last = key.split(".")
    for part in head:
        node = node[part]
    node[last] = value
    with pytest.raises(ConfigError) as info:
        validate(data)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(named) and repr(value).split("[")[0][:4] in message
    assert "allowed" in message or "must" in message or "needs" in message


def test_an_unknown_field_is_refused_with_the_allowed_names():
    with pytest.raises(ConfigError, match=r"unknown config field 'critic.widht'.*'hidden'"):
        validate({"critic": {"widht": 3}})


def test_least_squares_critic_rule_needs_a_critic_linear_in_its_weights():
    data = to_dict(Config())
    data["critic"].update(name="mlp", rule="rls")
    with pytest.raises(ConfigError, match=r"critic.rule='rls' is not allowed with critic.name='mlp'"):
        validate(data)


@pytest.mark.parametrize("group", ["critic", "actor", "plant"])
def test_every_group_option_lists_every_schema_field_so_any_override_composes(group):
    import dataclasses

    from slvsc_torch.config import ActorConfig, CriticConfig, PlantConfig

    fields = {
        f.name
        for f in dataclasses.fields(
            {"critic": CriticConfig, "actor": ActorConfig, "plant": PlantConfig}[group]
        )
    }
    for option in sorted((Path(CONF) / group).glob("*.yaml")):
        keys = set(OmegaConf.load(option))
        assert keys == fields, f"{option.name}: missing {sorted(fields - keys)}"
        composed(
            [
                f"{group}={option.stem}",
                f"{group}.{sorted(fields)[0]}={OmegaConf.load(option)[sorted(fields)[0]]}",
            ]
        )
