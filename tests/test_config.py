"""The real Hydra configs compose, and every bad value is refused with one line before any work."""

import dataclasses

import pytest
from omegaconf import OmegaConf

from slvsc_torch.build import build_plant, compose, validate
from slvsc_torch.config import CONF_DIR, TARGETS, Config, ConfigError, compose_data, to_dict


def test_compose_takes_groups_and_fields_as_the_command_line_does():
    cfg = compose(["critic=mlp", "seed=3"])
    assert isinstance(cfg, Config) and cfg.seed == 3
    assert cfg.critic.model["_target_"] == "slvsc_torch.control.critic.MLPCritic" and cfg.critic.cycles == 3
    assert cfg.actor == Config().actor  # the other groups at their defaults


BAD_OVERRIDES = [
    ("critic=nope", "critic='nope' is not known; allowed: ['linear',"),
    ("+experiment=nope", "experiment='nope' is not known; allowed: ['paper'"),
    ("nokey=3", "unknown config field 'nokey'; allowed here: ['seed',"),
    ("critic.nokey=1", "unknown config field 'critic.nokey'; allowed here: ['model',"),
    ("plant.nokey=1", "Could not override 'plant.nokey': to append to your config use +plant.nokey=1"),
    (  # a mapping merges into the entry there: another class's arguments are a group option
        "critic.model={_target_: slvsc_torch.control.critic.MLPCritic, hidden: 16}",
        "Could not override 'critic.model': critic.model.hidden is not a key of the entry",
    ),
    ("seed", "Error parsing override 'seed': missing EQUAL"),
    ("seed=abc", "seed='abc' is not allowed"),
    ("gamma=2", "gamma=2.0 is not allowed; it must satisfy 0 < gamma < 1"),
    # refused up front, not when the critic is built for them (where the line named critic.model)
    ("learners=1000000000000", "learners=1000000000000 is not allowed; it must be <= 1048576 (2**20;"),
    ("critic.cycles=1000000000000", "critic.cycles=1000000000000 is not allowed; it must be <= 10000"),
    ("+rule.reinit_trials=1000000000000", "unknown config field 'rule.reinit_trials'; ADHDP takes none"),
]


@pytest.mark.parametrize(("override", "message"), BAD_OVERRIDES, ids=[o for o, _ in BAD_OVERRIDES])
def test_a_bad_override_is_one_line_naming_it(override, message):
    with pytest.raises(ConfigError) as info:
        compose(["seed=1", override])
    text = str(info.value)
    assert text.startswith(message) and "\n" not in text, text


def test_default_config_keeps_section_5_2s_settings_but_the_cart_band():
    cfg = compose()
    plant = build_plant(cfg)
    assert (cfg.gamma, cfg.surface.c0, plant.tau) == (0.95, 10.0, 0.02)
    assert (cfg.lr_critic, cfg.lr_actor, cfg.learn_s, plant.input_limits) == (0.03, 0.03, 30.0, (10.0,))
    assert cfg.surface.delta == [2.0, 12.0]  # the paper's delta2 = 24 lets the cart drift off


def test_paper_experiment_restores_the_papers_band_and_no_exploration():
    cfg = compose(["+experiment=paper"])
    assert cfg.surface.delta == [2.0, 24.0] and cfg.actor.explore == 0.0
    assert cfg.gamma == 0.95 and cfg.failure.cost == 20.0 and cfg.actor.update_on_failure


def test_yaml_defaults_agree_with_the_schema_defaults():
    # the plant yaml lists the cart-pole's physical parameters (at the class defaults) for overriding;
    # validation fills the surface from the plant (its tuned_surface) on both paths
    yaml, schema = compose(), validate(to_dict(Config()))
    assert dataclasses.replace(yaml, plant=schema.plant) == schema
    assert vars(build_plant(yaml)) == vars(build_plant(schema))


CRITIC, ACTOR = "slvsc_torch.control.critic.", "slvsc_torch.control.actor."
GROUPS = [
    (
        ["critic=mlp", "actor=mlp"],
        {"critic.model._target_": CRITIC + "MLPCritic", "actor.model._target_": ACTOR + "MLPActor"},
    ),
    (
        ["critic=raw", "actor=raw"],
        {
            "critic.model._target_": CRITIC + "RawLinearCritic",
            "actor.model._target_": ACTOR + "RawLinearActor",
        },
    ),
    (["actor=greedy"], {"actor.model": None, "critic.model._target_": CRITIC + "RBFCritic"}),
    (
        ["+experiment=paper"],
        {
            "critic.model._target_": CRITIC + "RawLinearCritic",
            "surface.delta": [2.0, 24.0],
            "failure.cost": 20.0,
        },
    ),
    (
        ["learners=256", "gamma=0.9", "critic=mlp", "critic.model.hidden=9"],
        {"learners": 256, "gamma": 0.9, "critic.model.hidden": 9},
    ),
    (
        ["plant.equations=florian", "plant.integrator=rk4", "plant.substeps=4"],
        {"plant.equations": "florian", "plant.integrator": "rk4", "plant.substeps": 4},
    ),
]


@pytest.mark.parametrize(("overrides", "expected"), GROUPS, ids=[" ".join(o) for o, _ in GROUPS])
def test_config_groups_compose_and_validate(overrides, expected):
    cfg = compose(overrides)
    assert isinstance(cfg, Config) and cfg != Config()
    for dotted, value in expected.items():
        node = cfg
        for part in dotted.split("."):
            node = node[part] if isinstance(node, dict) else getattr(node, part)
        assert node == value, dotted


def test_paper_experiment_selects_the_literal_models():
    cfg = compose(["+experiment=paper"])
    models = (cfg.critic.model["_target_"], cfg.actor.model["_target_"], cfg.actor.output)
    assert models == (CRITIC + "RawLinearCritic", ACTOR + "RawLinearActor", "bang_bang")


def test_evaluate_config_adds_only_the_checkpoint_field():
    data = compose_data(config_name="evaluate")
    assert data.pop("checkpoint") is None
    validate(data)


BAD = [
    ("gamma", 1.0, "gamma"),
    ("gamma", 0.0, "gamma"),
    ("plant.tau", 0.0, "plant.tau"),
    ("surface.c0", -1.0, "surface.c0"),
    ("surface.c0", [10.0, 0.0], "surface.c0[1]"),
    ("surface.c0", [10.0], "surface.c0"),
    ("surface.c0", "steep", "surface.c0"),
    ("surface.delta", [2.0, 0.0], "surface.delta[1]"),
    ("surface.delta", [2.0], "surface.delta"),
    ("lr_critic", -1.0, "lr_critic"),
    ("lr_actor", -0.1, "lr_actor"),
    ("learners", 0, "learners"),
    ("learn_s", 0.0, "learn_s"),
    ("plant.integrator", "leapfrog", "plant.integrator"),
    ("plant._target_", "slvsc_torch.plants.Unicycle", "plant._target_"),
    ("plant.equations", "wrong", "plant.equations"),
    ("critic.model._target_", "slvsc_torch.control.critic.Transformer", "critic.model._target_"),
    ("actor.model._target_", "torch.nn.Linear", "actor.model._target_"),
    ("actor.output", "sigmoid", "actor.output"),
    ("plant.substeps", 0, "plant.substeps"),
    ("device", "tpu", "device"),
    ("eval.episodes", 0, "eval.episodes"),
    ("eval.settle_s", 60.0, "eval.settle_s"),
    ("plant.target_band", [0.0, None], "plant.target_band"),
    ("plant.target_band", [-0.1, None], "plant.target_band"),
    ("plant.failure_limits", [0.2, 2.4], "plant.failure_limits"),
    ("plant.init_half_width", [0.1, 0.0, 0.0, -1.0], "plant.init_half_width"),
    ("plant.input_limits", [10.0, 10.0], "plant.input_limits"),
    ("eval.half_width", [0.1, 0.0, 0.0], "eval.half_width"),
    ("learners", "many", "learners"),
    ("gamma", "high", "gamma"),
    ("plant.mu_c", -0.1, "plant.mu_c"),
    ("actor.explore", 1.5, "actor.explore"),
    ("threads", 0, "threads"),
    ("compile", "sometimes", "compile"),
    ("learners", 2**20 + 1, "learners"),
    ("critic.cycles", 10**4 + 1, "critic.cycles"),
    ("actor.cycles", 10**12, "actor.cycles"),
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
    with pytest.raises(ConfigError, match=r"unknown config field 'critic.widht'.*'cycles'"):
        validate({"critic": {"widht": 3}})
    with pytest.raises(
        ConfigError, match=r"unknown config field 'critic.model.widht'; MLPCritic takes: .*'hidden'"
    ):
        validate({"critic": {"model": {"_target_": CRITIC + "MLPCritic", "widht": 3}}})
    with pytest.raises(ConfigError, match=r"unknown config field 'plant.mass'; CartPole takes: .*'m_c'"):
        validate({"plant": {"_target_": "slvsc_torch.plants.CartPole", "mass": 3}})


def test_the_learners_weights_together_are_capped_in_one_line_naming_learners():
    """``learners`` x the weights of one learner's models at most 2**30: checked on the models built for
    one learner, so that a large model is refused before it is built for all of them."""
    compose(["learners=1048576"])  # the default models: 164 weights a learner
    with pytest.raises(ConfigError) as info:
        compose(["learners=1048576", "critic.model.centers=25"])  # 1250 + 2 weights a learner
    text = str(info.value)
    assert "\n" not in text and text.startswith(
        "learners=1048576 is not allowed with 1252 weights per learner (the critic, action and rule "
        "models); learners x weights must be <= 2**30 (1073741824): at most 857621 learners"
    ), text


@pytest.mark.parametrize(
    "override", ["critic.rule=rls", "critic.replay=30", "critic.bellman=residual", "actor.loss=J"]
)
def test_the_deleted_adhdp_options_are_unknown_fields(override):
    """RLS-TD, replay, the residual Bellman error and ``E_a = J`` are gone (no table used them)."""
    key = override.partition("=")[0]
    with pytest.raises(ConfigError, match=rf"^unknown config field '{key}'; allowed here: \['model'"):
        compose([override])


@pytest.mark.parametrize("group", ["critic", "actor"])
def test_model_options_give_only_their_model_and_any_schema_field_overrides_on_top(group):
    """The group yamls repeat no schema field at its default (an option may set its own, as
    ``critic=mlp`` sets ``cycles``); every field still composes from the command line."""
    defaults = to_dict(Config())[group]
    for option in sorted((CONF_DIR / group).glob("*.yaml")):
        own = OmegaConf.to_container(OmegaConf.load(option))
        assert "model" in own, option.name
        for key, value in own.items():
            assert key == "model" or (key in defaults and value != defaults[key]), (option.name, key)
        cfg = compose([f"{group}={option.stem}", f"{group}.cycles=3", f"{group}.init_std=0.2"])
        assert getattr(cfg, group).cycles == 3 and getattr(cfg, group).init_std == 0.2


def test_the_plant_yaml_lists_only_constructor_arguments_and_overrides_compose():
    import inspect

    from slvsc_torch.plants import CartPole

    keys = set(OmegaConf.load(CONF_DIR / "plant" / "cartpole.yaml")) - {"_target_"}
    assert keys <= set(inspect.signature(CartPole).parameters)
    plant = build_plant(compose(["plant.m_c=2.0", "+plant.input_limits=[5.0]"]))
    assert (
        plant.m_c == 2.0 and plant.input_limits == (5.0,) and plant.failure_limits == CartPole.failure_limits
    )


def _flat(node, prefix=""):
    if isinstance(node, dict) and "_target_" not in node:
        for k, v in node.items():
            yield from _flat(v, f"{prefix}{k}.")
    else:
        yield prefix[:-1], node


GROUPS_DIRS = sorted(d.name for d in CONF_DIR.iterdir() if d.is_dir() and d.name != "hydra")


@pytest.mark.parametrize("group", GROUPS_DIRS)
def test_every_group_yaml_lists_only_what_differs_from_the_schema(group):
    """A schema field appears in a group's yaml only at a value other than its default; a ``_target_``
    entry (a plant, model, rule or baseline) lists only arguments its class takes, which the yaml
    holds so that the command line can override them without a ``+``. An experiment, and a rule's
    published setup on a plant (``published/RULE_PLANT.yaml``), pins a published setting whole, so that
    a later change of a default does not move it; a protocol option names itself (``protocol.name``)
    even where it is the default."""
    import inspect

    from slvsc_torch.config import target_class
    from slvsc_torch.plants import CartPole

    defaults = dict(_flat(to_dict(Config())))
    for option in sorted((CONF_DIR / group).glob("*.yaml")):
        text = option.read_text()
        data = OmegaConf.to_container(OmegaConf.load(option))
        chooser = OmegaConf.load(option)  # the yaml whose defaults list selects the models
        plant_class = CartPole  # a rule's own plant setup is the cart-pole's
        if group == "published":  # RULE_PLANT.yaml: the rule's models, the plant's arguments
            rules = [r.stem for r in (CONF_DIR / "rule").glob("*.yaml")]
            rule = next(r for r in rules if option.stem.startswith(f"{r}_"))
            plant = OmegaConf.to_container(
                OmegaConf.load(CONF_DIR / "plant" / f"{option.stem.removeprefix(f'{rule}_')}.yaml")
            )
            chooser = OmegaConf.load(CONF_DIR / "rule" / f"{rule}.yaml")
            plant_class = target_class("plant", plant.get("plant", plant))  # a _global_ yaml or not
        data.pop("defaults", None)
        if "@package _global_" not in text:
            data = {group: data}
        for key, value in _flat(data):
            if isinstance(value, dict) and "_target_" in value:
                module, _, name = value["_target_"].rpartition(".")
                cls = (
                    target_class(key, value)
                    if key in TARGETS
                    else getattr(__import__(module, fromlist=[name]), name)
                )
                takes = set(inspect.signature(cls).parameters) | set(getattr(cls, "SPEC_ARGS", ()))
                assert set(value) - {"_target_"} <= takes, (option.name, key)
            elif key.startswith("plant.") and "@package _global_" in text:  # a rule's own plant setup
                takes = set(inspect.signature(plant_class).parameters) | set(plant_class.SPEC_ARGS)
                assert key.removeprefix("plant.") in takes, (option.name, key)
            elif key.startswith(("critic.model.", "actor.model.")) and "@package _global_" in text:
                # a rule's own model setup: an argument of the model its defaults list selects
                head = key.split(".")[0]
                chosen = next(d[f"override /{head}"] for d in chooser["defaults"]
                              if f"override /{head}" in d)  # fmt: skip
                entry = OmegaConf.to_container(OmegaConf.load(CONF_DIR / head / f"{chosen}.yaml"))["model"]
                cls = target_class(f"{head}.model", entry)
                assert key.rpartition(".")[2] in inspect.signature(cls).parameters, (option.name, key)
            elif group not in ("experiment", "published") and key != "protocol.name":
                assert key in defaults and value != defaults[key], (option.name, key, value)
