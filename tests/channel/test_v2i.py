import numpy as np
import pytest

from v2i2v.channel.v2i import ChannelConfig, V2IChannel

DT = 0.05


def make(**kw):
    return V2IChannel(ChannelConfig(**kw), DT, np.random.default_rng(0))


def test_message_arrives_exactly_one_delay_later():
    ch = make(delay_s=0.1)
    ch.send(1.0, "rsu", "cav.1", "a")
    assert ch.deliver(1.05) == []
    (msg,) = ch.deliver(1.1)
    assert (msg.sent_s, msg.receiver, msg.payload) == (1.0, "cav.1", "a")
    assert ch.deliver(5.0) == []


def test_zero_delay_delivers_in_the_same_step():
    ch = make(delay_s=0.0)
    ch.send(2.0, "rsu", "cav.1", 1)
    assert [m.payload for m in ch.deliver(2.0)] == [1]


@pytest.mark.parametrize("delay", [0.03, 0.07, 0.051])
def test_misaligned_delay_is_an_error(delay):
    with pytest.raises(ValueError, match="not a whole multiple of the step"):
        make(delay_s=delay)


def test_negative_delay_is_an_error():
    with pytest.raises(ValueError, match="delay_s must be >= 0"):
        ChannelConfig(delay_s=-0.05)


def test_jitter_only_delays_and_keeps_order_of_due_times():
    ch = make(delay_s=0.05, jitter_s=0.05)
    for k in range(200):
        ch.send(k * DT, "rsu", "cav", k)
    got = []
    for k in range(400):
        for m in ch.deliver(k * DT):
            assert k * DT >= m.sent_s + 0.05 - 1e-9
            got.append(m.payload)
    assert sorted(got) == list(range(200))
    assert got != list(range(200))  # jitter reorders some messages


def test_bernoulli_loss_rate():
    ch = make(loss="bernoulli", loss_prob=0.2)
    n = 20000
    delivered = sum(ch.send(0.0, "rsu", "cav", k) for k in range(n))
    assert abs((n - delivered) / n - 0.2) < 0.02
    assert ch.stats()["lost"] == n - delivered


def test_bursty_loss_rate_and_burst_length():
    ch = make(loss="bursty", loss_prob=0.2, burst_length=5.0)
    ok = np.array([ch.send(0.0, "rsu", "cav", k) for k in range(50000)])
    lost = ~ok
    assert abs(lost.mean() - 0.2) < 0.03
    # mean run length of consecutive losses
    edges = np.diff(np.concatenate([[0], lost.astype(int), [0]]))
    runs = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    assert 4.0 < runs.mean() < 6.0


def test_same_seed_same_losses():
    ch1, ch2 = make(loss="bursty", loss_prob=0.3), make(loss="bursty", loss_prob=0.3)
    assert [ch1.send(0, "r", "c", k) for k in range(500)] == [ch2.send(0, "r", "c", k) for k in range(500)]
