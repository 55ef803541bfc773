"""Derived label quantities and confidences against hand-computed numbers."""

import numpy as np
import pytest

from omnimimic_jax.labels import events

FPS = 50.0


def test_load_shares():
    force = np.zeros((2, 4, 3))
    force[0, :, 2] = [30.0, 10.0, 0.0, 60.0]
    force[1, :, 2] = [1.0, 0.0, 0.0, 0.0]  # 1 N total < 5 % of m g: unloaded
    shares = events.load_shares(force, total_mass=10.0, gravity=10.0)
    np.testing.assert_allclose(shares[0], [0.3, 0.1, 0.0, 0.6])
    np.testing.assert_array_equal(shares[1], 0.0)


def test_contact_changes_and_transitions():
    contact = np.array([[0, 1], [1, 1], [1, 1], [0, 1], [0, 1]], dtype=bool)
    contact = np.pad(contact, ((0, 0), (0, 2)))
    change = events.contact_changes(contact)
    np.testing.assert_array_equal(change[:, 0], [0, 1, 0, -1, 0])
    np.testing.assert_array_equal(events.transition_frames(contact), [1, 1, 1, 1, 0])


def test_touchdown_impulse_window():
    n = 12
    contact = np.zeros((n, 4), dtype=bool)
    contact[2:9, 0] = True  # touchdown of FL at frame 2
    contact[10:, 1] = True  # touchdown of FR at frame 10: window runs past the end
    force = np.zeros((n, 4, 3))
    force[2:9, 0] = [1.0, 0.0, 50.0]
    valid = np.ones(n, dtype=bool)
    impulse, ok = events.touchdown_impulses(force, contact, valid, FPS)
    assert events.window_frames(FPS) == 5
    np.testing.assert_allclose(impulse[2, 0], [5 * 1.0 / 50, 0.0, 5 * 50.0 / 50])  # 0.1 s x force
    assert ok[2, 0] and not ok[10, 1] and ok.sum() == 1
    valid[4] = False
    _, ok = events.touchdown_impulses(force, contact, valid, FPS)
    assert not ok[2, 0]


def test_forward_confidence():
    contact = np.zeros((5, 4), dtype=bool)
    contact[3:, 0] = True
    rmse = np.array([0.0, 0.1, 0.0, 0.0, 0.0])
    c = events.forward_confidence(rmse, contact)
    np.testing.assert_allclose(c, [1.0, np.exp(-1.0), 0.5, 0.5, 1.0])


def test_completed_confidence():
    n = 10
    contact = np.ones((n, 4), dtype=bool)
    correction = np.zeros((n, 18))
    correction[1, 3:6] = 15.0 * np.sqrt(2.0)  # angular RMS over 6 base terms: 30/30 * 0.5 ... see below
    impulse = np.zeros((n, 4, 3))
    ok = np.zeros((n, 4), dtype=bool)
    c = events.completed_confidence(correction, contact, impulse, ok, np.ones(4), FPS)
    # Frame 1: scaled base correction sqrt(3 * (15 sqrt2 / 30)^2 / 6) = 0.5 -> exp(-0.5 / 0.5).
    assert c[1] == pytest.approx(np.exp(-1.0))
    np.testing.assert_allclose(np.delete(c, 1), 1.0)
    # A touchdown at frame 4 with a failed reconstruction scales frames 4-8 by 0.25 (and the
    # transition frames 3-4 by 0.5).
    contact[:4, 2] = False
    c = events.completed_confidence(correction * 0, contact, impulse, ok, np.ones(4), FPS)
    np.testing.assert_allclose(c, [1, 1, 1, 0.5, 0.125, 0.25, 0.25, 0.25, 0.25, 1])
    # A valid touchdown whose impulse exceeds 1.25 x the forward envelope scales its window by 0.5.
    ok[4, 2] = True
    impulse[4, 2] = [0.0, 0.0, 2.0]
    c = events.completed_confidence(correction * 0, contact, impulse, ok, np.full(4, 1.0), FPS)
    np.testing.assert_allclose(c, [1, 1, 1, 0.5, 0.25, 0.5, 0.5, 0.5, 0.5, 1])
