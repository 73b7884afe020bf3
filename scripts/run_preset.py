"""The training preset a run used, read from its own config.toml, for the report scripts.

Reads both layouts of the file: version 2 (grouped tables: [task], [budget], [normalizer], ...)
and version 1 (no `version` key; nearly every field at the top level).
"""
import tomllib

# Where version 1 kept the fields the reports read.
_V1 = {("task", "name"): "task", ("budget", "batch_size"): "batch_size", ("budget", "updates_per_epoch"): "updates_per_epoch", ("normalizer", "grid_scale"): "grid_scale", ("budget", "eval_every"): "eval_every"}


def load(config_path):
    """The run's config as a dict."""
    with open(config_path, "rb") as f:
        return tomllib.load(f)


def field(config, table, key, default):
    """A field by its version-2 place, from a config of either version."""
    if "version" in config:
        return config.get(table, {}).get(key, default)
    return config.get(_V1[(table, key)], default)


def describe(config):
    """'3x256 relu, batch 256, 10 updates per level per epoch' for a loaded config."""
    low = config.get("low", {})
    hidden = low.get("hidden", [256, 256, 256])
    net = f"{len(hidden)}x{hidden[0]}" if len(set(hidden)) == 1 else "-".join(map(str, hidden))
    grid = field(config, "normalizer", "grid_scale", 1.0)
    # Only the maze's observation has a wall grid for the factor to scale.
    scaled = f", grid inputs x {grid:g}" if grid != 1.0 and field(config, "task", "name", "maze") == "maze" else ""
    return f"{net} {low.get('activation', 'relu').lower()}, batch {field(config, 'budget', 'batch_size', 256)}, {updates(config)} updates per level per epoch{scaled}"


def updates(config):
    """Gradient updates per level per epoch."""
    return field(config, "budget", "updates_per_epoch", 10)
