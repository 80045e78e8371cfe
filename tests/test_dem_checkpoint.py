"""Checkpoint files (hopperflow.dem.checkpoint) without LAMMPS: a restart file stands in
for LAMMPS' own. The newest valid checkpoint is used; a damaged (truncated, edited or
half-written) one is passed over and said so; one of other inputs is refused; an
interrupted write leaves the previous ones as they were."""

import json

import numpy as np
import pytest

from hopperflow import InputError
from hopperflow.dem import DEMInputs
from hopperflow.dem.checkpoint import CheckpointStore

P = DEMInputs(mu=0.3, alpha_deg=30.0, outlet=0.032, particle_diameter=0.004, time=0.4)


def write(store, number, inputs=P, payload=b"restart"):
    scratch = store.begin()
    (scratch / "restart.lammps").write_bytes(payload * 100)
    meta = {"inputs": inputs.to_dict(), "phase": "discharge", "step": number, "rng": {}}
    return store.commit(scratch, number, meta, {"t": np.arange(number, dtype=float)})


def test_the_newest_checkpoint_is_used_and_two_are_kept(tmp_path):
    store = CheckpointStore(tmp_path)
    for n in (1, 2, 3):
        write(store, n)
    assert sorted(p.name for p in store.root.iterdir()) == ["000002", "000003"]
    c = store.latest(P)
    assert c.path.name == "000003" and c.passed_over == []
    assert c.meta["step"] == 3 and c.arrays["t"].tolist() == [0.0, 1.0, 2.0]


@pytest.mark.parametrize(
    "damage, said",
    [
        (lambda d: (d / "restart.lammps").write_bytes(b"trunc"), "does not match its checksum"),
        (lambda d: (d / "state.npz").unlink(), "state.npz is missing"),
        (lambda d: (d / "meta.json").write_text("{"), "meta.json unreadable"),
        (lambda d: (d / "meta.json").unlink(), "no meta.json"),
    ],
)
def test_a_damaged_newest_checkpoint_is_passed_over_and_said_so(tmp_path, damage, said):
    store = CheckpointStore(tmp_path)
    write(store, 4)
    damage(write(store, 8))
    c = store.latest(P)
    assert c.path.name == "000004"
    assert len(c.passed_over) == 1 and "checkpoint 000008 is damaged" in c.passed_over[0]
    assert said in c.passed_over[0]


def test_when_every_checkpoint_is_damaged_nothing_is_resumed(tmp_path):
    store = CheckpointStore(tmp_path)
    for n in (1, 2):
        (write(store, n) / "restart.lammps").write_bytes(b"")
    with pytest.raises(InputError, match=r"every checkpoint .* is damaged.*--force"):
        store.latest(P)


def test_a_checkpoint_of_other_inputs_is_refused(tmp_path):
    store = CheckpointStore(tmp_path)
    write(store, 1, inputs=DEMInputs(mu=0.5, alpha_deg=30.0, outlet=0.032,
                                     particle_diameter=0.004, time=0.4))  # fmt: skip
    with pytest.raises(InputError, match=r"restart files .* other inputs \(mu, wall_friction\)"):
        store.latest(P)
    # how often a run checkpoints is not what it simulates
    store.remove()
    write(store, 1)
    other = DEMInputs(**{**P.to_dict(), "checkpoint_interval": 0.2})
    assert store.latest(other).path.name == "000001"


def test_an_interrupted_write_leaves_the_previous_checkpoint_and_its_leftover_is_cleared(
    tmp_path,
):
    store = CheckpointStore(tmp_path)
    write(store, 1)
    scratch = store.begin()  # killed after LAMMPS wrote its file, before the rename
    (scratch / "restart.lammps").write_bytes(b"half")
    assert store.latest(P).path.name == "000001"
    store.clear_scratch()
    assert sorted(p.name for p in store.root.iterdir()) == ["000001"]


def test_meta_carries_the_checksums_and_format(tmp_path):
    store = CheckpointStore(tmp_path)
    d = write(store, 1)
    meta = json.loads((d / "meta.json").read_text())
    assert meta["format"] == 1 and set(meta["sha256"]) == {"restart.lammps", "state.npz"}
