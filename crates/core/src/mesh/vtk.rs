//! VTK XML unstructured grid (.vtu) export, readable by ParaView.

use std::fmt::Write as _;
use std::path::Path;

use super::{ElementOrder, Mesh};
use crate::error::Error;

/// A field to write with the mesh.
pub enum Field<'a> {
    PointScalar(&'a str, &'a [f64]),
    PointVector(&'a str, &'a [[f64; 3]]),
    CellScalar(&'a str, &'a [f64]),
}

/// VTK's wedge ordering as VTK itself computes with it: its older documentation says the first triangle's
/// normal points away from the second, but VTK's cell-size and mesh-quality filters (checked with VTK 9.7)
/// give positive volume to the Abaqus ordering used here, so the nodes go out in our order.
const VTK_LINEAR: [usize; 6] = [0, 1, 2, 3, 4, 5];
const VTK_QUADRATIC: [usize; 15] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14];

fn write_array(out: &mut String, name: &str, components: usize, values: impl Iterator<Item = f64>) {
    let _ = write!(
        out,
        "        <DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"ascii\">\n          "
    );
    for (i, v) in values.enumerate() {
        if i > 0 && i % 12 == 0 {
            out.push_str("\n          ");
        }
        let _ = write!(out, "{v:.9e} ");
    }
    out.push_str("\n        </DataArray>\n");
}

/// The mesh (and optional fields) as .vtu text.
pub fn to_vtu(mesh: &Mesh, fields: &[Field<'_>]) -> String {
    let (map, cell_type): (&[usize], u8) = match mesh.order {
        ElementOrder::Linear => (&VTK_LINEAR, 13),
        ElementOrder::Quadratic => (&VTK_QUADRATIC, 26),
    };
    let ne = mesh.element_count();
    let mut out = String::with_capacity(mesh.nodes.len() * 80 + ne * 100);
    out.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <UnstructuredGrid>\n");
    let _ = writeln!(out, "    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{ne}\">", mesh.nodes.len());
    out.push_str("      <Points>\n");
    write_array(&mut out, "Points", 3, mesh.nodes.iter().flatten().copied());
    out.push_str(
        "      </Points>\n      <Cells>\n        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n",
    );
    for e in 0..ne {
        let el = mesh.element(e);
        out.push_str("          ");
        for &k in map {
            let _ = write!(out, "{} ", el[k]);
        }
        out.push('\n');
    }
    out.push_str(
        "        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n          ",
    );
    for e in 0..ne {
        let _ = write!(out, "{} ", (e + 1) * map.len());
    }
    out.push_str(
        "\n        </DataArray>\n        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n          ",
    );
    for _ in 0..ne {
        let _ = write!(out, "{cell_type} ");
    }
    out.push_str("\n        </DataArray>\n      </Cells>\n      <PointData>\n");
    write_array(&mut out, "depth_fraction", 1, mesh.node_info.iter().map(|i| i.fraction));
    write_array(
        &mut out,
        "duplicated",
        1,
        mesh.node_info.iter().enumerate().map(|(k, i)| f64::from(u8::from(i.original != k))),
    );
    for f in fields {
        match f {
            Field::PointScalar(name, v) => write_array(&mut out, name, 1, v.iter().copied()),
            Field::PointVector(name, v) => write_array(&mut out, name, 3, v.iter().flatten().copied()),
            Field::CellScalar(..) => {}
        }
    }
    out.push_str("      </PointData>\n      <CellData>\n");
    write_array(&mut out, "layer", 1, mesh.element_layer.iter().map(|&l| l as f64));
    // 0 cornea, 1 limbus, 2 sclera (`Region::index`).
    write_array(&mut out, "region", 1, mesh.element_region.iter().map(|r| r.index() as f64));
    for f in fields {
        if let Field::CellScalar(name, v) = f {
            write_array(&mut out, name, 1, v.iter().copied());
        }
    }
    out.push_str("      </CellData>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    out
}

pub fn write_vtu(mesh: &Mesh, fields: &[Field<'_>], path: &Path) -> Result<(), Error> {
    std::fs::write(path, to_vtu(mesh, fields)).map_err(|source| Error::Write { path: path.to_path_buf(), source })
}
