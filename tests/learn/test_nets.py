"""The actor's smooth log-std bound (``v2i2v.learn.nets.bound_log_std``)."""

import math

import torch

from v2i2v.learn.nets import LOG_STD_MAX, LOG_STD_MIN, bound_log_std

FLOOR = LOG_STD_MAX - math.log1p(math.exp(LOG_STD_MAX - LOG_STD_MIN))  # the documented lower limit, -5.0009


def test_log_std_stays_in_its_bounds_and_keeps_a_gradient_beyond_them():
    raw = torch.linspace(-20.0, 20.0, 401, requires_grad=True)  # steps of 0.1
    out = bound_log_std(raw)
    out.sum().backward()
    assert bool(((out >= FLOOR - 1e-5) & (out <= LOG_STD_MAX)).all()) and FLOOR > LOG_STD_MIN - 0.01
    mid = out[100:301]  # [-10, 10]; further out float32 saturates
    assert bool((mid[1:] > mid[:-1]).all())  # monotonic: a larger raw value is a larger std
    assert raw.grad[140] > 0.1 and raw.grad[230] > 0.1  # at -6 and 3: past either bound a clamp passes none
    assert bool((raw.grad[100:301] > 0.0).all())  # on [-10, 10]


def test_log_std_is_close_to_the_identity_inside_the_range():
    raw = torch.tensor([-3.0, -2.0, -1.5, -1.0, 0.0])
    assert bool(((bound_log_std(raw) - raw).abs() <= 0.13).all())
    assert abs(float(bound_log_std(torch.tensor(-1.5))) + 1.5) < 0.01
