"""Scenario configuration: the typed tree, ``--set`` overrides, validation, ``--help-config``.

>>> from atcr_mj.config import ScenarioConfig, apply_override, validate
>>> cfg = ScenarioConfig()
>>> apply_override(cfg, "duration", "20")
>>> validate(cfg).duration
20.0

* :mod:`.schema` — the dataclasses (each section checks its own ranges) and introspection
  (``leaves``, ``help_config``, ``to_dict``, ``ignored_by``: keys an engine ignores);
* :mod:`.overrides` — ``coerce``, ``apply_override``, ``parse_set``, ``load_json``;
* :mod:`.validate` — the checks that span sections.
"""

from ..errors import ConfigError
from .overrides import apply_override, coerce, load_json, parse_set
from .schema import (
    CONTROLLERS,
    DEFAULT_CONTROL_DT,
    ENGINES,
    OBSERVERS,
    REFERENCES,
    InitialConfig,
    LimitsConfig,
    ReferenceConfig,
    ScenarioConfig,
    help_config,
    ignored_by,
    leaves,
    to_dict,
    type_name,
)
from .validate import validate

__all__ = [
    "CONTROLLERS", "DEFAULT_CONTROL_DT", "ENGINES", "OBSERVERS", "REFERENCES", "ConfigError",
    "InitialConfig", "LimitsConfig", "ReferenceConfig", "ScenarioConfig", "apply_override",
    "coerce", "help_config", "ignored_by", "leaves", "load_json", "parse_set", "to_dict",
    "type_name", "validate",
]
