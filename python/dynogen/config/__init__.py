"""The validated bench configuration: one TOML file, loaded into frozen typed objects."""
from .loader import default_config_text, load_config, parse_config
from .schema import BenchConfig, ConfigError

__all__ = ["BenchConfig", "ConfigError", "default_config_text", "load_config", "parse_config"]
