"""Train self-learning variable structure controllers (the main job).

    python scripts/train.py                                   # Section 5.2 defaults, 1000 learners
    python scripts/train.py learners=256 gamma=0.9 critic=mlp
    python scripts/train.py -m seed=0,1,2 critic=rbf,mlp    # Hydra multirun
    python scripts/train.py resume=outputs/.../checkpoints/last.pt
    python scripts/train.py -m hydra/sweeper=optuna_gamma      # Optuna search (``sweep`` extra)

The run directory (Hydra's output dir) gets .hydra/, tensorboard/, checkpoints/last.pt, metrics.json
and states.png; metrics are also printed as JSON on stdout, and one line for a person on stderr
(``success 0.972 [0.961, 0.980] of 1000 learners, 10.3 s, outputs/DATE/TIME``). The function returns
the success rate, the objective of Hydra's optimizing sweepers.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from slvsc_torch.build import scale_words, start_words, validate
from slvsc_torch.cli import check_parallel_threads, explicit_override_keys, fail, run_summary
from slvsc_torch.config import RESUMABLE, ConfigError, check_compatible, merge_overrides, target_class
from slvsc_torch.control.surface import surface_line
from slvsc_torch.io.checkpoint import CheckpointError, load_checkpoint
from slvsc_torch.runner import Interrupted, train


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> float:
    out_dir = HydraConfig.get().runtime.output_dir
    try:
        composed = OmegaConf.to_container(cfg, resolve=True)
        conf = validate(composed)
        oversubscribed = check_parallel_threads(conf.threads)
        if oversubscribed:
            raise ConfigError(oversubscribed)
        if conf.resume:
            saved = load_checkpoint(conf.resume)["config"]
            merged = merge_overrides(saved, composed, explicit_override_keys(), allowed=RESUMABLE)
            conf = validate(merged)
            check_compatible(saved, merged, conf.resume)
        tuned = target_class("plant", conf.plant).tuned_surface is not None
        line = scale_words(conf) or surface_line(
            composed["surface"], tuned, conf.surface.c0, conf.surface.delta
        )
        print(f"{line}; {start_words(conf)}", file=sys.stderr)
        metrics = train(conf, out_dir)
    except (ConfigError, CheckpointError) as exc:
        fail(str(exc))
    except Interrupted as exc:
        print(
            f"interrupted by {exc}: checkpoint written to {Path(out_dir) / 'checkpoints' / 'last.pt'}; "
            f"continue with resume=<that path>",
            file=sys.stderr,
        )
        sys.exit(128 + exc.signum)
    print(json.dumps(metrics), flush=True)
    print(run_summary(metrics, out_dir), file=sys.stderr, flush=True)
    return float(metrics["success_rate"])


if __name__ == "__main__":
    main()
