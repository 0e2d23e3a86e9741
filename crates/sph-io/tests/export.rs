//! PLY and VTK exports, parsed back by hand: header as the formats specify, values bit-exact.

mod common;

use common::{scratch_dir, synthetic_frame};
use sph_io::{ExportFormat, IoError, export_frame, write_ply, write_vtk};

fn find(haystack: &[u8], needle: &[u8]) -> usize {
    haystack
        .windows(needle.len())
        .position(|w| w == needle)
        .unwrap_or_else(|| panic!("`{}` not found", String::from_utf8_lossy(needle)))
        + needle.len()
}

fn floats(bytes: &[u8], at: usize, count: usize, big_endian: bool) -> Vec<u32> {
    (0..count)
        .map(|k| {
            let b: [u8; 4] = bytes[at + 4 * k..at + 4 * k + 4].try_into().unwrap();
            if big_endian {
                u32::from_be_bytes(b)
            } else {
                u32::from_le_bytes(b)
            }
        })
        .collect()
}

#[test]
fn ply_has_one_vertex_per_particle_with_every_field() {
    let frame = synthetic_frame(3, 17);
    let mut bytes = Vec::new();
    write_ply(&frame, &mut bytes).unwrap();
    let body = find(&bytes, b"end_header\n");
    let header = String::from_utf8(bytes[..body].to_vec()).unwrap();
    assert!(header.starts_with("ply\nformat binary_little_endian 1.0\n"));
    assert!(header.contains("element vertex 17\n"));
    let properties: Vec<&str> = header
        .lines()
        .filter_map(|l| l.strip_prefix("property float "))
        .collect();
    assert_eq!(
        properties,
        ["x", "y", "z", "vx", "vy", "vz", "density", "pressure"]
    );
    assert_eq!(bytes.len() - body, 17 * 32, "nothing after the vertices");
    let values = floats(&bytes, body, 17 * 8, false);
    for i in 0..17 {
        let row = &values[8 * i..8 * i + 8];
        assert_eq!(row[0], frame.positions[i][0].to_bits());
        assert_eq!(row[2], frame.positions[i][2].to_bits());
        assert_eq!(row[4], frame.velocities[i][1].to_bits());
        assert_eq!(row[6], frame.densities[i].to_bits());
        assert_eq!(row[7], frame.pressures[i].to_bits());
    }
}

#[test]
fn vtk_holds_points_vertices_and_point_data() {
    let n = 9;
    let frame = synthetic_frame(2, n);
    let mut bytes = Vec::new();
    write_vtk(&frame, &mut bytes).unwrap();
    assert!(bytes.starts_with(b"# vtk DataFile Version 3.0\n"));
    let bits3 = |v: &[[f32; 3]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
    let at = find(&bytes, format!("POINTS {n} float\n").as_bytes());
    assert_eq!(floats(&bytes, at, 3 * n, true), bits3(&frame.positions));
    let at = find(&bytes, format!("VERTICES {n} {}\n", 2 * n).as_bytes());
    let cells = floats(&bytes, at, 2 * n, true);
    for i in 0..n {
        assert_eq!(
            (cells[2 * i], cells[2 * i + 1]),
            (1, i as u32),
            "vertex cell {i}"
        );
    }
    let at = find(&bytes, b"VECTORS velocity float\n");
    assert_eq!(floats(&bytes, at, 3 * n, true), bits3(&frame.velocities));
    let at = find(&bytes, b"SCALARS density float 1\nLOOKUP_TABLE default\n");
    let density: Vec<u32> = frame.densities.iter().map(|x| x.to_bits()).collect();
    assert_eq!(floats(&bytes, at, n, true), density);
    let at = find(&bytes, b"SCALARS pressure float 1\nLOOKUP_TABLE default\n");
    let pressure: Vec<u32> = frame.pressures.iter().map(|x| x.to_bits()).collect();
    assert_eq!(floats(&bytes, at, n, true), pressure);
}

#[test]
fn export_frame_writes_the_file_or_names_the_path() {
    let dir = scratch_dir("export");
    let frame = synthetic_frame(1, 5);
    for format in [ExportFormat::Ply, ExportFormat::Vtk] {
        let path = dir.join(format!("f.{}", format.extension()));
        export_frame(&frame, format, &path).unwrap();
        let mut expected = Vec::new();
        match format {
            ExportFormat::Ply => write_ply(&frame, &mut expected).unwrap(),
            ExportFormat::Vtk => write_vtk(&frame, &mut expected).unwrap(),
        }
        assert_eq!(std::fs::read(&path).unwrap(), expected);
    }
    let missing = dir.join("no/such/folder/f.ply");
    let err = export_frame(&frame, ExportFormat::Ply, &missing).unwrap_err();
    assert!(matches!(err, IoError::Export { .. }));
    assert!(err.to_string().contains("no/such/folder/f.ply"), "{err}");
}
