//! What Foxglove sees: the file read with the `mcap` crate's own reader and the `/particles`
//! message decoded with `prost-reflect` from the schema stored in the file — an independent
//! decode path that shares no code with `sph_io::Recording`.

mod common;

use common::{all_walls, scratch_dir, synthetic_frame, synthetic_stats};
use prost_reflect::{DescriptorPool, DynamicMessage, Value};
use sph_io::{POINT_FIELDS, Recorder, RecorderOptions};

fn field<'a>(message: &'a DynamicMessage, name: &str) -> std::borrow::Cow<'a, Value> {
    message
        .get_field_by_name(name)
        .unwrap_or_else(|| panic!("field {name}"))
}

#[test]
fn particles_decode_from_the_schema_in_the_file() {
    let dir = scratch_dir("foxglove");
    let path = dir.join("run.mcap");
    let mut recorder = Recorder::create(&path, RecorderOptions::default()).unwrap();
    recorder.write_walls(0.0, &all_walls()).unwrap();
    for index in 0..3 {
        recorder.write_stats(&synthetic_stats(index, 50)).unwrap();
        recorder
            .write_frame(synthetic_frame(index, 50).as_ref())
            .unwrap();
    }
    recorder.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();

    // The summary section and index are there, as Foxglove's indexed reader wants them.
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    assert!(!summary.chunk_indexes.is_empty());
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd")
    );
    let stats = summary.stats.expect("a statistics record");
    assert_eq!(stats.message_count, 7);
    assert_eq!(stats.channel_count, 3);
    assert_eq!(stats.message_start_time, 0);
    assert_eq!(stats.message_end_time, 20_000_000);

    let mut frames = 0;
    let mut stats_seen = 0;
    let mut walls_seen = 0;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let schema = message
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        match message.channel.topic.as_str() {
            "/particles" => {
                assert_eq!(message.channel.message_encoding, "protobuf");
                assert_eq!(schema.name, "foxglove.PointCloud");
                assert_eq!(schema.encoding, "protobuf");
                // The schema is a FileDescriptorSet that carries its dependencies.
                let pool = DescriptorPool::decode(&schema.data[..]).unwrap();
                for dependency in [
                    "foxglove.Pose",
                    "foxglove.Vector3",
                    "foxglove.Quaternion",
                    "foxglove.PackedElementField",
                    "google.protobuf.Timestamp",
                ] {
                    assert!(
                        pool.get_message_by_name(dependency).is_some(),
                        "{dependency} missing from the schema"
                    );
                }
                let descriptor = pool.get_message_by_name("foxglove.PointCloud").unwrap();
                let cloud = DynamicMessage::decode(descriptor, &message.data[..]).unwrap();

                let expected = synthetic_frame(frames, 50);
                assert_eq!(message.log_time, expected.log_time_ns);
                assert_eq!(field(&cloud, "frame_id").as_str(), Some("world"));
                assert_eq!(field(&cloud, "point_stride").as_u32(), Some(32));
                let timestamp = field(&cloud, "timestamp");
                let timestamp = timestamp.as_message().unwrap();
                let seconds = field(timestamp, "seconds").as_i64().unwrap();
                let nanos = field(timestamp, "nanos").as_i32().unwrap();
                assert_eq!(
                    seconds as u64 * 1_000_000_000 + nanos as u64,
                    expected.log_time_ns
                );

                let fields = field(&cloud, "fields");
                let fields = fields.as_list().unwrap();
                assert_eq!(fields.len(), POINT_FIELDS.len());
                for (k, (f, name)) in fields.iter().zip(POINT_FIELDS).enumerate() {
                    let f = f.as_message().unwrap();
                    assert_eq!(field(f, "name").as_str(), Some(name));
                    assert_eq!(field(f, "offset").as_u32(), Some(4 * k as u32));
                    let float32 = pool
                        .get_enum_by_name("foxglove.PackedElementField.NumericType")
                        .unwrap()
                        .get_value_by_name("FLOAT32")
                        .unwrap()
                        .number();
                    assert_eq!(field(f, "type").as_enum_number(), Some(float32));
                }
                let data = field(&cloud, "data");
                let data = data.as_bytes().unwrap();
                assert_eq!(data.len(), 50 * 32);
                let read = |i: usize, k: usize| {
                    let at = 32 * i + 4 * k;
                    f32::from_le_bytes(data[at..at + 4].try_into().unwrap())
                };
                for i in 0..50 {
                    assert_eq!(read(i, 0).to_bits(), expected.positions[i][0].to_bits());
                    assert_eq!(read(i, 2).to_bits(), expected.positions[i][2].to_bits());
                    assert_eq!(read(i, 4).to_bits(), expected.velocities[i][1].to_bits());
                    assert_eq!(read(i, 6).to_bits(), expected.densities[i].to_bits());
                    assert_eq!(read(i, 7).to_bits(), expected.pressures[i].to_bits());
                }
                frames += 1;
            }
            "/stats" => {
                assert_eq!(message.channel.message_encoding, "json");
                assert_eq!(schema.encoding, "jsonschema");
                let schema: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
                let value: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
                let object = value.as_object().unwrap();
                let properties = schema["properties"].as_object().unwrap();
                let mut keys: Vec<_> = object.keys().collect();
                let mut declared: Vec<_> = properties.keys().collect();
                keys.sort();
                declared.sort();
                assert_eq!(
                    keys, declared,
                    "the JSON schema describes every stats field"
                );
                for required in schema["required"].as_array().unwrap() {
                    assert!(object.contains_key(required.as_str().unwrap()));
                }
                assert_eq!(value["step"], stats_seen as u64 * 7);
                stats_seen += 1;
            }
            "/walls" => {
                assert_eq!(schema.name, "foxglove.SceneUpdate");
                let pool = DescriptorPool::decode(&schema.data[..]).unwrap();
                let descriptor = pool.get_message_by_name("foxglove.SceneUpdate").unwrap();
                let update = DynamicMessage::decode(descriptor, &message.data[..]).unwrap();
                let entities = field(&update, "entities");
                let entities = entities.as_list().unwrap();
                assert_eq!(entities.len(), all_walls().len());
                let first = entities[1].as_message().unwrap();
                assert_eq!(field(first, "id").as_str(), Some("tank"));
                assert_eq!(field(first, "frame_id").as_str(), Some("world"));
                let cubes = field(first, "cubes");
                let cube = cubes.as_list().unwrap()[0].as_message().unwrap().clone();
                let size = field(&cube, "size");
                let size = size.as_message().unwrap();
                assert!((field(size, "x").as_f64().unwrap() - 1.6).abs() < 1e-6);
                walls_seen += 1;
            }
            other => panic!("unexpected topic {other}"),
        }
    }
    assert_eq!((frames, stats_seen, walls_seen), (3, 3, 1));
}
