use super::*;
use crate::model::ScaleNetConfig;
use crate::model_file::LoadedModel;

/// A tiny model's file and the model loaded from it for inference.
fn tiny_model() -> (Vec<u8>, LoadedModel) {
    let network = ScaleNetConfig::new().with_width(0.25).with_input_px(32).with_head_width(8);
    let meta = ModelMeta::new(network.clone(), 96.0, [2.0, 10.0], "unit test");
    let device = Device::flex();
    device.seed(11);
    let net = network.init(&device).with_output_bias(4.0);
    let bytes = model_file::to_bytes(&net, &meta).unwrap();
    let loaded = model_file::from_bytes(&bytes, "tiny.lise", &device).unwrap();
    (bytes, loaded)
}

/// A photo's examples: textures of varying grain, labelled `truth_of(reading)`
/// from what `net` reads of each.
fn photo(name: &str, seed: u32, net: &ScaleNet, truth_of: impl Fn(f64) -> f64) -> PhotoExamples {
    let (count, px) = (12usize, 32u32);
    let mut pixels = Vec::new();
    for i in 0..count as u32 {
        let period = 3 + (seed + i) % 7;
        for y in 0..px {
            for x in 0..px {
                let v = ((x / period + y / period + seed) % 2) * 160 + (x * 13 + y * 7 + i * 29) % 60;
                pixels.push(v as u8);
            }
        }
    }
    let mut ex = PhotoExamples {
        photo: name.into(),
        marker_mm: 40.0,
        marker_px_per_mm: 4.0,
        patch_px: 96.0,
        input_px: px,
        squares: vec![[100.0, 100.0, 0.0]; count],
        labels: vec![1.0; count],
        pixels,
    };
    let mut predictor = crate::model::NetPredictor::new(net, px, Device::flex());
    let read = ex.read_by(&mut predictor, 40.0).unwrap().predicted;
    ex.labels = read.into_iter().map(truth_of).collect();
    ex
}

fn features(head: &Head, net: &ScaleNet, photos: &[PhotoExamples], spec: &TuneSpec) -> Vec<PhotoFeatures> {
    photos.iter().map(|p| head.features(net, p, 40.0, spec, &Device::flex()).unwrap()).collect()
}

fn quick() -> TuneSpec {
    TuneSpec { views: 2, steps: 60, learning_rate: 1e-2, ..TuneSpec::default() }
}

#[test]
fn a_model_that_reads_a_structure_low_is_tuned_and_the_tuning_is_earned() {
    let (bytes, loaded) = tiny_model();
    let head = Head::of_model(&bytes, "tiny.lise", &Device::flex()).unwrap();
    let photos: Vec<PhotoExamples> = (0..4).map(|k| photo(&format!("p{k}.jpg"), k, &loaded.net, |r| r * 1.3)).collect();
    let rows = features(&head, &loaded.net, &photos, &quick());
    assert!(rows.iter().all(PhotoFeatures::is_whole));
    let mut calls = Vec::new();
    let tuning = head
        .tune(&rows, &quick(), &Device::flex(), &mut |done, all| {
            calls.push((done, all));
            true
        })
        .unwrap();
    let s = &tuning.summary;
    assert_eq!((s.photos, s.examples, s.verdict), (4, 48, Verdict::Better), "{s:?}");
    assert!((s.error_before - 23.1).abs() < 0.5, "{s:?}");
    assert!(s.error_after.unwrap() < 5.0, "{s:?}");
    assert_eq!(calls, [(1, 5), (2, 5), (3, 5), (4, 5), (5, 5)]);
    assert!(s.sentence().starts_with("Tuned to this structure on 4 photos (48 examples)"), "{}", s.sentence());
}

#[test]
fn the_tuned_model_file_reads_as_the_tuning_did() {
    let (bytes, loaded) = tiny_model();
    let head = Head::of_model(&bytes, "tiny.lise", &Device::flex()).unwrap();
    let photos: Vec<PhotoExamples> = (0..3).map(|k| photo(&format!("p{k}.jpg"), k, &loaded.net, |r| r * 0.8)).collect();
    let rows = features(&head, &loaded.net, &photos, &quick());
    let tuning = head.tune(&rows, &quick(), &Device::flex(), &mut |_, _| true).unwrap();
    let tuned = tuned_model_bytes(&bytes, "tiny.lise", &tuning, "Bridge 7").unwrap();
    let model = model_file::from_bytes(&tuned, "tuned.lise", &Device::flex()).unwrap();
    assert!(
        model.meta.note.starts_with("last layer tuned to Bridge 7 on 3 photos (36 examples)"),
        "{}",
        model.meta.note
    );
    let mut predictor = crate::model::NetPredictor::new(&model.net, 32, Device::flex());
    let readings = photos[0].read_by(&mut predictor, 40.0).unwrap();
    let by_head = head.error_on(&tuning.output, &rows[0]).unwrap();
    assert!((readings.error().unwrap() - by_head).abs() < 1e-3, "{readings:?} against {by_head}");
    assert!(by_head < 5.0, "{by_head}");
}

#[test]
fn one_photo_cannot_earn_a_tuning_and_mismatched_or_cancelled_ones_say_so() {
    let (bytes, loaded) = tiny_model();
    let head = Head::of_model(&bytes, "tiny.lise", &Device::flex()).unwrap();
    let photos = [photo("a.jpg", 1, &loaded.net, |r| r), photo("b.jpg", 2, &loaded.net, |r| r)];
    let rows = features(&head, &loaded.net, &photos, &quick());
    let one = head.tune(&rows[..1], &quick(), &Device::flex(), &mut |_, _| true).unwrap();
    assert_eq!((one.summary.verdict, one.summary.error_after), (Verdict::TooFew, None));
    let cancelled = head.tune(&rows, &quick(), &Device::flex(), &mut |done, _| done < 1);
    assert!(matches!(cancelled, Err(TuneError::Cancelled)), "{cancelled:?}");
    let mut cut = rows.clone();
    cut[1].rows.truncate(10);
    let err = head.tune(&cut, &quick(), &Device::flex(), &mut |_, _| true).unwrap_err();
    assert!(err.to_string().starts_with("the examples of b.jpg were computed for another model"), "{err}");
    assert!(matches!(head.tune(&[], &quick(), &Device::flex(), &mut |_, _| true), Err(TuneError::NoExamples)));
}
