"""A run's config is rebuilt from its own config.json, not from today's defaults: a default that
changed since, or a key added since, does not change (or refuse) a resumed or evaluated run."""

import json

import pytest

from hdmpjax.overrides import ConfigError, apply_overrides, restore, to_dict
from hdmpjax.training.pickplace_config import PickPlaceConfig


def saved(cfg) -> dict:
    return json.loads(json.dumps(to_dict(cfg)))  # as config.json reads back


def test_a_saved_config_round_trips_with_its_tuples_and_types():
    cfg = apply_overrides(PickPlaceConfig(), ["env.object_pos=[0.3, -0.2, 0.04]", "seeds=3"])
    back, added = restore(PickPlaceConfig(), saved(cfg))
    assert back == cfg and added == []
    assert isinstance(back.hierarchy.option_prior[1], tuple)  # nested lists come back as tuples
    hash(back)  # a frozen config stays hashable (jit's static arguments)


def test_saved_values_win_over_todays_defaults_and_added_keys_take_their_first_declaration():
    old = saved(PickPlaceConfig())
    old["sub"]["prior_weight"] = 2.0  # a default that changed since (it was 2)
    old["train"]["meta_updates"] = 64
    for key in ("pretrain_lr", "pretrain_lr_end", "pretrain_standardized"):
        del old[key]  # keys added since the run was made
    cfg, added = restore(PickPlaceConfig(), old)
    assert cfg.sub.prior_weight == 2.0 and cfg.train.meta_updates == 64
    assert added == ["pretrain_lr", "pretrain_lr_end", "pretrain_standardized"]
    # HRLConfig's declarations (the computation before the keys), not PickPlaceConfig's 3e-3
    assert (cfg.pretrain_lr, cfg.pretrain_lr_end, cfg.pretrain_standardized) == (1e-4, None, False)


def test_a_damaged_or_foreign_saved_config_is_named():
    old = saved(PickPlaceConfig())
    del old["train"]["meta_updates"]  # not an added key: the file is damaged
    with pytest.raises(ConfigError, match=r"it has no train\.meta_updates"):
        restore(PickPlaceConfig(), old)
    old = saved(PickPlaceConfig())
    old["meta"]["no_such_key"] = 1
    with pytest.raises(ConfigError, match=r"meta\.no_such_key is saved, but this hdmpjax has no"):
        restore(PickPlaceConfig(), old)
    old = saved(PickPlaceConfig())
    old["train"]["meta_updates"] = "many"
    with pytest.raises(ConfigError, match=r"train\.meta_updates must be int"):
        restore(PickPlaceConfig(), old)
