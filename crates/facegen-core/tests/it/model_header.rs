//! Every field of a model file's header is checked on load (issue 12, item 4): the demo model's
//! file with one field edited through the safetensors metadata (or one tensor replaced) is one
//! clear error naming the file, the field, what was expected and what was found.

use std::collections::HashMap;

use facegen_core::{Error, Model};
use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use serde_json::{Map, Value, json};

type Tensor = (String, Dtype, Vec<usize>, Vec<u8>);

/// The demo model's file with `edit_info` applied to its `model` description and `edit_tensors`
/// to its tensors.
fn rewritten(
    edit_info: impl Fn(&mut Map<String, Value>),
    edit_tensors: impl Fn(&mut Vec<Tensor>),
) -> Vec<u8> {
    let bytes = facegen_demo::trained().to_bytes().unwrap();
    let (_, header) = SafeTensors::read_metadata(&bytes).unwrap();
    let mut metadata: HashMap<String, String> = header.metadata().clone().unwrap();
    let mut info: Value = serde_json::from_str(&metadata["model"]).unwrap();
    edit_info(info.as_object_mut().unwrap());
    metadata.insert("model".to_owned(), info.to_string());
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let mut tensors: Vec<Tensor> = st
        .tensors()
        .into_iter()
        .map(|(name, t)| (name, t.dtype(), t.shape().to_vec(), t.data().to_vec()))
        .collect();
    edit_tensors(&mut tensors);
    let views: Vec<(String, TensorView<'_>)> = tensors
        .iter()
        .map(|(name, dtype, shape, data)| {
            (
                name.clone(),
                TensorView::new(*dtype, shape.clone(), data).unwrap(),
            )
        })
        .collect();
    safetensors::serialize(views, Some(metadata)).unwrap()
}

fn header(edit: impl Fn(&mut Map<String, Value>)) -> Vec<u8> {
    rewritten(edit, |_| {})
}

/// Writes `bytes` as `name` and loads it: the error, as one line, which names the file and
/// contains every one of `want`.
fn refused(name: &str, bytes: &[u8], want: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    let err = Model::load(&path).unwrap_err();
    assert!(matches!(err, Error::Format { .. }), "{err}");
    let text = err.to_string();
    assert!(!text.contains('\n'), "more than one line: {text}");
    assert!(text.contains(name), "the file is not named: {text}");
    for w in want {
        assert!(text.contains(w), "'{w}' missing from: {text}");
    }
}

fn cells() -> usize {
    let m = facegen_demo::trained();
    m.persons().len() * m.expressions().len()
}

#[test]
fn the_unedited_file_loads() {
    let model = facegen_demo::trained();
    assert_eq!(&Model::from_bytes(&header(|_| {})).unwrap(), model);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.facegen");
    model.save(&path).unwrap();
    assert_eq!(&Model::load(&path).unwrap(), model);
}

#[test]
fn person_and_expression_names_are_non_empty_and_unique() {
    refused(
        "no_persons.facegen",
        &header(|i| {
            i.insert("persons".into(), json!([]));
        }),
        &["`persons`", "at least one name", "found none"],
    );
    refused(
        "twice.facegen",
        &header(|i| {
            let first = i["expressions"][0].clone();
            i["expressions"][1] = first;
        }),
        &["`expressions`", "unique", "twice"],
    );
    refused(
        "empty_name.facegen",
        &header(|i| i["persons"][2] = json!("")),
        &["`persons[2]`", "empty"],
    );
}

#[test]
fn ranks_are_at_least_one_within_their_modes_and_match_the_tensors() {
    refused(
        "rank0.facegen",
        &header(|i| i["motion_ranks"][0] = json!(0)),
        &["`motion_ranks[0]`", "from 1 to 3", "found 0"],
    );
    refused(
        "rank_big.facegen",
        &header(|i| i["head_ranks"][1] = json!(7)),
        &["`head_ranks[1]`", "from 1 to 3", "found 7"],
    );
    refused(
        "geometry_rank.facegen",
        &header(|i| i["geometry_ranks"][1] = json!(2)),
        &["`geometry_ranks[1]`", "from 1 to 1", "found 2"],
    );
    // In range, but not what the tensors were written with.
    let r3 = facegen_demo::trained().motion_decomposition().ranks[2];
    refused(
        "rank_shape.facegen",
        &header(|i| i["motion_ranks"][2] = json!(r3 - 1)),
        &["'motion.core'", "expected shape", "found"],
    );
}

#[test]
fn kernel_centres_are_within_the_kernel_limit() {
    refused(
        "centres.facegen",
        &header(|i| {
            i["kernel"]["centers"] = json!(100_000);
            i["centers"] = json!(100_000);
        }),
        &["`kernel.centers`", "3 to 256", "found 100000"],
    );
    refused(
        "centres_disagree.facegen",
        &header(|i| i["centers"] = json!(7)),
        &["`centers`", "found 7"],
    );
    refused(
        "sigma.facegen",
        &header(|i| i["kernel"]["sigma"] = json!(-1.0)),
        &["`kernel.sigma`", "positive", "found -1"],
    );
}

#[test]
fn frame_counts_are_at_least_the_minimum() {
    refused(
        "frames0.facegen",
        &header(|i| i["frame_counts"][4] = json!(0)),
        &["`frame_counts[4]`", "at least 3 frames", "found 0"],
    );
}

#[test]
fn frame_rates_are_positive_and_finite() {
    refused(
        "fps.facegen",
        &header(|i| i["fps"] = json!(-30.0)),
        &["`fps`", "positive, finite", "found -30"],
    );
    // Beyond f32: refused as it is read (serde does not round it to infinity).
    refused(
        "fps_inf.facegen",
        &header(|i| i["fps"] = json!(1e39)),
        &["damaged", "out of range"],
    );
    refused(
        "cell_fps.facegen",
        &header(|i| {
            let mut rates = vec![json!(30.0); cells()];
            rates[1] = json!(0.0);
            i.insert("cell_fps".into(), Value::Array(rates));
        }),
        &["`cell_fps[1]`", "positive, finite", "found 0"],
    );
}

#[test]
fn the_pivot_and_the_fit_are_finite() {
    // JSON has no infinity: a number beyond f64 is a damaged header, not a pivot at infinity.
    let bytes = facegen_demo::trained().to_bytes().unwrap();
    let (_, st) = SafeTensors::read_metadata(&bytes).unwrap();
    let mut metadata: HashMap<String, String> = st.metadata().clone().unwrap();
    let text = metadata["model"].clone();
    let at = text.find("\"pivot\":[").unwrap() + "\"pivot\":[".len();
    let end = at + text[at..].find(']').unwrap();
    metadata.insert(
        "model".into(),
        format!("{}0,1e400,0{}", &text[..at], &text[end..]),
    );
    let tensors = SafeTensors::deserialize(&bytes).unwrap();
    let infinite = safetensors::serialize(tensors.tensors(), Some(metadata)).unwrap();
    refused("pivot.facegen", &infinite, &["damaged", "out of range"]);
    refused(
        "fit.facegen",
        &header(|i| i["fit"][0]["mean"] = json!(-1.0)),
        &["`fit[0]`", "finite errors", "found mean -1"],
    );
}

#[test]
fn per_cell_vectors_hold_one_entry_per_cell() {
    let n = cells();
    for field in ["frame_counts", "fit", "observed", "cell_fps"] {
        refused(
            &format!("{field}.facegen"),
            &header(|i| {
                let mut list = i[field].as_array().cloned().unwrap_or_default();
                if list.is_empty() {
                    list = vec![json!(30.0); n];
                }
                list.pop();
                i.insert(field.into(), Value::Array(list));
            }),
            &[
                &format!("`{field}`"),
                &format!("expected {n} entries"),
                &format!("found {}", n - 1),
                "do not match",
            ],
        );
    }
    // The timing curves: one offset more than cells.
    refused(
        "timing.facegen",
        &rewritten(
            |_| {},
            |tensors| {
                let t = tensors
                    .iter_mut()
                    .find(|t| t.0 == "timing.offsets")
                    .unwrap();
                t.2 = vec![t.2[0] - 1];
                t.3.truncate(t.3.len() - 4);
            },
        ),
        &["'timing.offsets'", &format!("expected shape [{}]", n + 1)],
    );
    // A curve of one sample, or one that goes back.
    refused(
        "timing_values.facegen",
        &rewritten(
            |_| {},
            |tensors| {
                let t = tensors
                    .iter_mut()
                    .find(|t| t.0 == "timing.samples")
                    .unwrap();
                t.3[4..8].copy_from_slice(&2.0_f32.to_le_bytes());
            },
        ),
        &["'timing.samples', cell 0", "rising in [0, 1]"],
    );
}

#[test]
fn every_tensor_has_the_shape_the_header_implies() {
    let model = facegen_demo::trained();
    let v = model.vertex_count();
    refused(
        "vertices.facegen",
        &header(|i| i["vertices"] = json!(v + 1)),
        &["'motion.basis'", "expected shape", "found"],
    );
    refused(
        "vertices0.facegen",
        &header(|i| i["vertices"] = json!(0)),
        &["`vertices`", "found 0"],
    );
    refused(
        "faces.facegen",
        &header(|i| i["faces"] = json!(model.topology().faces.len() + 1)),
        &["'topology.sizes'", "expected shape"],
    );
    // A tensor of the right length but another shape.
    refused(
        "reshaped.facegen",
        &rewritten(
            |_| {},
            |tensors| {
                let t = tensors.iter_mut().find(|t| t.0 == "head.style").unwrap();
                t.2 = vec![t.2[0] * t.2[1]];
            },
        ),
        &["'head.style'", "expected shape", "found"],
    );
    // A dtype other than the one written.
    refused(
        "dtype.facegen",
        &rewritten(
            |_| {},
            |tensors| {
                let t = tensors.iter_mut().find(|t| t.0 == "geometry.core").unwrap();
                t.1 = Dtype::I64;
            },
        ),
        &["'geometry.core'", "dtype"],
    );
}

#[test]
fn a_saved_model_passes_its_own_checks() {
    // save() then load() round-trips the demo model exactly (the checks refuse nothing real).
    let model = facegen_demo::trained();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("again.facegen");
    model.save(&path).unwrap();
    let again = Model::load(&path).unwrap();
    assert_eq!(&again, model);
}

#[test]
fn a_truncated_file_names_the_file_and_the_tensor_cut() {
    let bytes = facegen_demo::trained().to_bytes().unwrap();
    refused(
        "cut.facegen",
        &bytes[..bytes.len() / 2],
        &["truncated", "tensor '", "ends at byte"],
    );
}

#[test]
fn the_header_records_the_retained_energy_of_each_mode() {
    // The demo model is trained at the default 99.9 %: each motion mode keeps at least that,
    // and the figures are the decomposition's own (derived again on loading).
    let model = facegen_demo::trained();
    let info = model.info();
    assert!((info.config.energy - 0.999).abs() < 1e-12);
    for (what, energy) in [("motion", info.motion_energy), ("head", info.head_energy)] {
        assert!(
            energy.iter().all(|&e| (0.999..=1.0 + 1e-12).contains(&e)),
            "{what}: {energy:?}"
        );
    }
    let reread = Model::from_bytes(&model.to_bytes().unwrap()).unwrap();
    assert_eq!(reread.info(), info);
}
