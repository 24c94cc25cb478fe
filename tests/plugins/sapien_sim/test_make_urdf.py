"""The shipped arm model is what its generator writes: an edit of the DH table, the masses or the
camera mount in make_urdf.py must come with the regenerated ur5_like.urdf, and the other way round."""

from pathlib import Path

from uvs_plugins.sapien_sim import make_urdf


def test_the_shipped_urdf_is_the_generators_output():
    shipped = Path(make_urdf.__file__).with_name("ur5_like.urdf")
    assert shipped.read_text() == make_urdf.urdf_text(), (
        "ur5_like.urdf differs from make_urdf.py's output: run `python -m uvs_plugins.sapien_sim.make_urdf`")


def test_the_generator_writes_the_file_next_to_it(tmp_path, monkeypatch, capsys):
    written = tmp_path / "make_urdf.py"
    monkeypatch.setattr(make_urdf, "__file__", str(written))
    make_urdf.main()
    assert (tmp_path / "ur5_like.urdf").read_text() == make_urdf.urdf_text()
    assert "wrote" in capsys.readouterr().out
