"""Files other tools open: GSD (HOOMD schema) through the `gsd` package, read back by
`gsd.hoomd.open` and analysed by freud; `vibrobox export frames` as extended XYZ and a LAMMPS
dump, parsed here and compared with the frames."""

from __future__ import annotations

import gsd.hoomd
import freud
import numpy as np
import pytest

import vibrobox
from conftest import cli


def test_to_gsd_reads_back_with_gsd(small, tmp_path):
    rec = vibrobox.open(small)
    out = tmp_path / "small.gsd"
    n = rec.to_gsd(out, every=1000)
    assert n == 9  # samples 0, 1000, ..., 8000
    with gsd.hoomd.open(out, "r") as traj:
        assert len(traj) == 9
        for k, g in enumerate(traj):
            f = rec[1000 * k]
            assert g.configuration.step == 1000 * k
            assert g.configuration.dimensions == 2
            # Ly is twice the piston-to-lid span (HOOMD boxes are periodic: no contact through
            # the walls).
            assert np.allclose(g.configuration.box, [0.2, 2 * (0.017 + 0.025), 0, 0, 0, 0])
            assert g.log["vibrobox/periodic_y"][0] == 0
            assert g.particles.N == 100
            # GSD stores float32: the centred positions to float32 rounding.
            assert np.array_equal(g.particles.position, f.centered().astype(np.float32))
            assert np.array_equal(g.particles.velocity[:, :2], f.velocity.astype(np.float32))
            assert np.all(g.particles.diameter == np.float32(0.002))
            assert g.log["vibrobox/t"][0] == f.t
            assert g.log["vibrobox/phase"][0] == f.phase
            # Every centred position lies inside the box.
            half = np.array([0.1, 0.021])
            assert np.all(np.abs(g.particles.position[:, :2]) <= half * (1 + 1e-6))


def test_freud_computes_the_radial_distribution_of_a_dense_frame(dense):
    """Hard disks: g(r) = 0 below contact (r < d, to float tolerance and one bin), and the
    contact peak of a dense packing stands well above 1 (the cluster of the paper's n = 5)."""
    rec = vibrobox.open(dense)
    f = rec[len(rec) // 2]
    d = rec.diameter
    rdf = freud.density.RDF(bins=60, r_max=6 * d)
    rdf.compute(system=f.system)
    r, g = rdf.bin_centers, rdf.rdf
    width = r[1] - r[0]
    assert np.all(g[r < d - width] == 0.0)
    assert g[(r > d) & (r < d + 2 * width)].max() > 3.0
    # The same through a freud Box (periodic in x only).
    box = rec.box.freud()
    assert box.is2D and box.periodic_x and not box.periodic_y


def parse_xyz(text):
    lines = text.splitlines()
    frames = []
    k = 0
    while k < len(lines):
        n = int(lines[k])
        head = lines[k + 1]
        rows = np.array([[float(x) for x in ln.split()[1:]] for ln in lines[k + 2 : k + 2 + n]])
        frames.append((head, rows))
        k += 2 + n
    return frames


def test_export_frames_xyz_and_lammps_dump_hold_the_exact_frames(small, tmp_path):
    rec = vibrobox.open(small)
    xyz = tmp_path / "f.xyz"
    dump = tmp_path / "f.lammpstrj"
    cli("export", "frames", small, "--every", "2000", "--out", xyz)
    cli("export", "frames", small, "--every", "2000", "--format", "lammps-dump", "--out", dump)
    frames = parse_xyz(xyz.read_text())
    assert len(frames) == 5
    for k, (head, rows) in enumerate(frames):
        f = rec[2000 * k]
        assert f"sample={2000 * k}" in head and 'pbc="T F F"' in head
        assert "Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1" in head
        assert np.array_equal(rows[:, 0:2], f.position)  # shortest round-trip text: exact
        assert np.array_equal(rows[:, 3:5], f.velocity)
        assert np.all(rows[:, 2] == 0.0) and np.all(rows[:, 6] == 0.001)
    text = dump.read_text().split("ITEM: TIME\n")[1:]
    assert len(text) == 5
    for k, block in enumerate(text):
        lines = block.splitlines()
        assert float(lines[0]) == rec[2000 * k].t
        assert lines[1] == "ITEM: TIMESTEP" and int(lines[2]) == 2000 * k
        assert lines[5] == "ITEM: BOX BOUNDS pp ff pp"
        atoms = np.array([[float(x) for x in ln.split()] for ln in lines[10:110]])
        assert np.array_equal(atoms[:, 0], np.arange(1, 101))
        assert np.array_equal(atoms[:, 2:4], rec[2000 * k].position)
        assert np.array_equal(atoms[:, 5:7], rec[2000 * k].velocity)


def test_export_frames_refuses_bad_input(small, tmp_path):
    r = cli("export", "frames", small, "--every", "0", check=False)
    assert r.returncode == 2 and "--every" in r.stderr
    r = cli("export", "frames", small, "--out", small, check=False)
    assert r.returncode == 2 and "the recording itself" in r.stderr
