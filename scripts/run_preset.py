"""The training preset a run used, read from its own config.toml, for the report scripts."""
import tomllib


def load(config_path):
    """The run's config as a dict."""
    with open(config_path, "rb") as f:
        return tomllib.load(f)


def describe(config):
    """'3x256 relu, batch 256, 10 updates per level per epoch' for a loaded config."""
    low = config.get("low", {})
    hidden = low.get("hidden", [256, 256, 256])
    net = f"{len(hidden)}x{hidden[0]}" if len(set(hidden)) == 1 else "-".join(map(str, hidden))
    grid = config.get("grid_scale", 1.0)
    # Only the maze's observation has a wall grid for the factor to scale.
    scaled = f", grid inputs x {grid:g}" if grid != 1.0 and config.get("task", "maze") == "maze" else ""
    return f"{net} {low.get('activation', 'relu').lower()}, batch {config.get('batch_size', 256)}, {updates(config)} updates per level per epoch{scaled}"


def updates(config):
    """Gradient updates per level per epoch."""
    return config.get("updates_per_epoch", 10)
