"""scripts/cost-model.py's reduce: the segmented tree against the whole-message bound."""
import importlib.util
import math
import types
from pathlib import Path

import numpy as np

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "cost-model.py"


def load_model():
    spec = importlib.util.spec_from_file_location("cost_model", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def settings(reduce, alpha=2e-6, beta=1e10, segment=65536):
    return types.SimpleNamespace(reduce=reduce, alpha=alpha, beta=beta, segment=segment)


def test_binomial_sends_the_whole_message_at_every_level():
    model = load_model()
    sizes = np.array([1e6, 4e6])
    got = model.reduce_seconds(1024, sizes, settings("binomial"))
    assert math.isclose(got, 10 * (2 * 2e-6 + 5e6 / 1e10))


def test_segments_follow_one_another_down_the_tree():
    model = load_model()
    a = settings("segmented")
    size = 64 * 65536.0  # 64 segments
    got = model.reduce_seconds(1024, np.array([size]), a)
    # 10 levels to fill the pipeline, then one segment a step: (10 + 64 - 1) steps of one segment each.
    assert math.isclose(got, 73 * (a.alpha + a.segment / a.beta))
    # A large message costs about its bandwidth once, not once a level: within 20% of size / beta here.
    assert got < 1.2 * size / a.beta + 73 * a.alpha
    assert got < model.reduce_seconds(1024, np.array([size]), settings("binomial")) / 5


def test_a_message_smaller_than_a_segment_pays_one_segment_a_level():
    model = load_model()
    a = settings("segmented")
    got = model.reduce_seconds(64, np.array([1000.0]), a)
    assert math.isclose(got, 6 * (a.alpha + a.segment / a.beta))
