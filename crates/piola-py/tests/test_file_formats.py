"""Frames and meshes in the binary formats of VTK and Gmsh: piola's
compressed frames as VTK and meshio read them, and the binary files
meshio and VTK write as piola reads them."""

import json
import os
import subprocess

import meshio
import numpy as np
import pytest
import vtk
from vtk.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray, vtk_to_numpy

import piola
from conftest import REPO


def vtk_grid(path):
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(path))
    reader.Update()
    return reader.GetOutput()


def test_compressed_frames_read_in_vtk_and_meshio_to_the_last_bit(tmp_path):
    world = piola.World.from_scene(REPO / "scenes" / "cantilever-3d.json")
    world.run(out=tmp_path / "run", frames=3)
    frame = tmp_path / "run" / "frames" / "00003.vtu"
    assert b'compressor="vtkZLibDataCompressor"' in frame.read_bytes()[:400]
    x, tets = world.positions("cantilever"), world.elements("cantilever")
    grid = vtk_grid(frame)
    # Binary Float64: the positions of the state, bitwise.
    assert np.array_equal(vtk_to_numpy(grid.GetPoints().GetData()), x)
    assert np.array_equal(vtk_to_numpy(grid.GetCells().GetConnectivityArray()).reshape(-1, 4), tets)
    j = vtk_to_numpy(grid.GetCellData().GetArray("J"))
    mesh = meshio.read(frame)
    assert np.array_equal(mesh.points, x)
    assert np.array_equal(mesh.cells_dict["tetra"], tets)
    assert np.array_equal(mesh.cell_data["J"][0], j)
    # The bar bends under gravity: J is not 1 everywhere, and stays positive.
    assert 0.0 < j.min() < 1.0 - 1e-9 and j.max() < 2.0


def test_point_fields_of_the_frames_are_the_worlds_bitwise(tmp_path):
    scene = json.loads((REPO / "scenes" / "cantilever-3d.json").read_text())
    names = ["von_mises_l2_projection", "cauchy_stress_volume_average", "principal_stresses_l2_projection"]
    scene["outputs"] = {"point_fields": names}
    world = piola.World.from_dict(scene)
    world.run(out=tmp_path / "run", frames=2)
    frame = tmp_path / "run" / "frames" / "00002.vtu"
    points = vtk_grid(frame).GetPointData()
    mesh = meshio.read(frame)
    n = len(world.positions("cantilever"))
    for name in names:
        ours = world.point_field("cantilever", name).reshape(n, -1)
        assert np.array_equal(vtk_to_numpy(points.GetArray(name)).reshape(n, -1), ours), name
        assert np.array_equal(mesh.point_data[name].reshape(n, -1), ours), name
    # The L2 projection is sharper than the average: its von Mises spans
    # a wider range, as the clamp's stress concentration shows.
    average = world.point_field("cantilever", "von_mises_volume_average")
    l2 = world.point_field("cantilever", "von_mises_l2_projection")
    assert l2.max() > average.max() > 0.0


def box():
    """A positively oriented tetrahedral box with coordinates of full precision."""
    v, e = piola.box_mesh([0.3, 0.1, 0.2], [3, 1, 2])
    return v * (1.0 + 1.0 / 3.0), e


# meshio's binary writers: VTK XML inline base64 (zlib or not), legacy VTK
# binary (big-endian), Gmsh MSH 2.2 and 4.1 binary.
MESHIO_FORMATS = [
    ("a.vtu", "vtu", {"binary": True, "compression": "zlib"}),
    ("b.vtu", "vtu", {"binary": True, "compression": None}),
    ("c.vtk", "vtk", {"binary": True}),
    ("d.msh", "gmsh22", {"binary": True}),
    ("e.msh", "gmsh", {"binary": True}),
]


@pytest.mark.parametrize("name,file_format,options", MESHIO_FORMATS)
def test_binary_meshes_meshio_writes_read_back_exactly(tmp_path, name, file_format, options):
    v, e = box()
    path = tmp_path / name
    mesh = meshio.Mesh(v, [("tetra", e)])
    if file_format.startswith("gmsh"):
        # Gmsh files carry physical and geometrical tags per element.
        tags = np.ones(len(e), dtype=np.int32)
        mesh.cell_data = {"gmsh:physical": [tags], "gmsh:geometrical": [tags]}
    meshio.write(path, mesh, file_format=file_format, **options)
    points, elements = piola.read_mesh(path)
    assert np.array_equal(points, v)
    assert np.array_equal(elements, e)


@pytest.mark.parametrize("header", ["UInt32", "UInt64"])
@pytest.mark.parametrize("encode", [False, True])
def test_appended_vtu_data_vtk_writes_reads_back_exactly(tmp_path, header, encode):
    v, e = box()
    grid = vtk.vtkUnstructuredGrid()
    points = vtk.vtkPoints()
    points.SetData(numpy_to_vtk(v, deep=True))
    grid.SetPoints(points)
    cells = vtk.vtkCellArray()
    offsets = np.arange(0, 4 * len(e) + 1, 4, dtype=np.int64)
    cells.SetData(numpy_to_vtkIdTypeArray(offsets, deep=True), numpy_to_vtkIdTypeArray(e.astype(np.int64).ravel(), deep=True))
    grid.SetCells(vtk.VTK_TETRA, cells)
    writer = vtk.vtkXMLUnstructuredGridWriter()
    path = tmp_path / "appended.vtu"
    writer.SetFileName(str(path))
    writer.SetInputData(grid)
    writer.SetDataModeToAppended()
    writer.SetEncodeAppendedData(encode)
    writer.SetHeaderType(vtk.vtkXMLWriter.UInt64 if header == "UInt64" else vtk.vtkXMLWriter.UInt32)
    writer.SetCompressorTypeToZLib()
    assert writer.Write() == 1
    points, elements = piola.read_mesh(path)
    assert np.array_equal(points, v)
    assert np.array_equal(elements, e)


def test_an_lzma_compressed_vtu_is_refused_with_the_compressor_named(tmp_path):
    v, e = box()
    path = tmp_path / "lzma.vtu"
    meshio.write(path, meshio.Mesh(v, [("tetra", e)]), file_format="vtu", binary=True, compression="lzma")
    with pytest.raises(ValueError, match="vtkLZMADataCompressor.*is not supported"):
        piola.read_mesh(path)


@pytest.mark.skipif("PIOLA_BIN" not in os.environ, reason="PIOLA_BIN (a built piola CLI) not set")
@pytest.mark.parametrize("name", ["a.msh", "b.vtk", "c.vtu"])
def test_binary_meshes_piola_writes_read_exactly_in_meshio_and_vtk(tmp_path, name):
    source = REPO / "scenes" / "meshes" / "le10-4.msh"
    out = tmp_path / name
    subprocess.run([os.environ["PIOLA_BIN"], "mesh", str(source), "--out", str(out), "--binary"], check=True, capture_output=True)
    head = out.read_bytes()[:300]
    assert {"a.msh": b"4.1 1 8", "b.vtk": b"BINARY", "c.vtu": b"vtkZLibDataCompressor"}[name] in head
    points, tets = piola.read_mesh(source)
    mesh = meshio.read(out)
    assert np.array_equal(mesh.points, points)
    assert np.array_equal(mesh.cells_dict["tetra"], tets)
    if name != "a.msh":
        reader = vtk.vtkUnstructuredGridReader() if name == "b.vtk" else vtk.vtkXMLUnstructuredGridReader()
        reader.SetFileName(str(out))
        reader.Update()
        grid = reader.GetOutput()
        assert np.array_equal(vtk_to_numpy(grid.GetPoints().GetData()), points)
        assert np.array_equal(vtk_to_numpy(grid.GetCells().GetConnectivityArray()).reshape(-1, 4), tets)
    # And piola reads back what it wrote.
    again, again_tets = piola.read_mesh(out)
    assert np.array_equal(again, points) and np.array_equal(again_tets, tets)
