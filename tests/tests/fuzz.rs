//! Every loader survives mutated and crafted files: demo `.npz` files, policy files, whole-run
//! checkpoints (state and buffers), config TOML and `history.jsonl`. Each case either loads or
//! gives an `Err`; none panics, and the process runs under a memory cap (`setrlimit`), so a file
//! that could force a huge allocation aborts the test instead of passing unseen.
//!
//! The mutations are seeded (`ChaCha8`, one stream per loader), so a failure names its case and
//! reruns identically: bit flips, truncations, overwritten and inserted byte runs, and, for the
//! text formats, numbers replaced by huge, negative or non-finite ones. The crafted files of
//! `tests/corpus/<loader>/` (each one a past or plausible crash) must all be refused.

use std::io::{Cursor, Read, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Cases per loader and mutation kind; enough to reach every header field, few enough for CI.
const CASES: usize = 150;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Caps the address space of this test process (8 GiB: the loaders, the trainer's networks and
/// rapier need well under 1 GiB here; thread stacks and the allocator's arenas take the rest).
/// The one `unsafe` call of the workspace: libc has no safe `setrlimit`.
#[allow(unsafe_code)]
fn memory_cap() {
    #[cfg(target_os = "linux")]
    {
        let cap = libc::rlimit { rlim_cur: 8 << 30, rlim_max: 8 << 30 };
        // SAFETY: setrlimit only reads the struct passed by reference.
        let rc = unsafe { libc::setrlimit(libc::RLIMIT_AS, &raw const cap) };
        assert_eq!(rc, 0, "setrlimit");
    }
}

/// One seeded mutation of `bytes`.
fn mutate(rng: &mut ChaCha8Rng, bytes: &[u8]) -> Vec<u8> {
    let mut out = bytes.to_vec();
    if out.is_empty() {
        return vec![rng.random()];
    }
    match rng.random_range(0..5) {
        0 => {
            for _ in 0..rng.random_range(1..=8) {
                let i = rng.random_range(0..out.len());
                out[i] ^= 1 << rng.random_range(0..8);
            }
        }
        1 => out.truncate(rng.random_range(0..out.len())),
        2 => {
            let start = rng.random_range(0..out.len());
            let end = (start + rng.random_range(1..=16)).min(out.len());
            for b in &mut out[start..end] {
                *b = rng.random();
            }
        }
        3 => {
            let at = rng.random_range(0..=out.len());
            let run: Vec<u8> = (0..rng.random_range(1..=16)).map(|_| rng.random()).collect();
            out.splice(at..at, run);
        }
        _ => {
            // 0xff runs: the largest lengths, counts and shapes a binary header can hold.
            let start = rng.random_range(0..out.len());
            let end = (start + rng.random_range(1..=8)).min(out.len());
            out[start..end].fill(0xff);
        }
    }
    out
}

/// One seeded mutation of a text: a number replaced by an extreme one, or a byte mutation.
fn mutate_text(rng: &mut ChaCha8Rng, text: &str) -> String {
    let numbers: Vec<(usize, usize)> = {
        let b = text.as_bytes();
        let mut spans = Vec::new();
        let mut i = 0;
        while i < b.len() {
            if b[i].is_ascii_digit() {
                let s = i;
                while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                    i += 1;
                }
                spans.push((s, i));
            } else {
                i += 1;
            }
        }
        spans
    };
    if numbers.is_empty() || rng.random_bool(0.3) {
        return String::from_utf8_lossy(&mutate(rng, text.as_bytes())).into_owned();
    }
    let (s, e) = numbers[rng.random_range(0..numbers.len())];
    let extreme = ["18446744073709551615", "9223372036854775807", "1e308", "-1", "0", "nan", "inf", "-inf", "1e-45", "4294967296"];
    format!("{}{}{}", &text[..s], extreme[rng.random_range(0..extreme.len())], &text[e..])
}

/// Runs `load` on every case; a panic fails the test with the loader, the case and the message.
fn survive<T>(what: &str, cases: impl IntoIterator<Item = T>, mut load: impl FnMut(&T) -> bool) -> (usize, usize) {
    let (mut ok, mut err) = (0, 0);
    for (i, case) in cases.into_iter().enumerate() {
        match catch_unwind(AssertUnwindSafe(|| load(&case))) {
            Ok(true) => ok += 1,
            Ok(false) => err += 1,
            Err(p) => {
                let why = p.downcast_ref::<&str>().map(|s| (*s).to_owned()).or_else(|| p.downcast_ref::<String>().cloned()).unwrap_or_default();
                panic!("{what}, case {i}: the loader panicked: {why}");
            }
        }
    }
    eprintln!("{what}: {ok} cases loaded, {err} refused, none panicked");
    (ok, err)
}

/// The files of `tests/corpus/<dir>/`.
fn corpus(dir: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let root = repo().join("tests/corpus").join(dir);
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(&root).map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_file() && !p.ends_with("README.md")).collect()).unwrap_or_default();
    files.sort();
    files.into_iter().map(|p| (p.clone(), std::fs::read(&p).expect("corpus file"))).collect()
}

/// Rewrites one entry of a zip archive (the `.npz` arrays one by one).
fn with_entry(archive: &[u8], index: usize, edit: impl FnOnce(&[u8]) -> Vec<u8>) -> Vec<u8> {
    let mut zin = zip::ZipArchive::new(Cursor::new(archive)).expect("zip");
    let mut zout = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let mut edit = Some(edit);
    for i in 0..zin.len() {
        let mut f = zin.by_index(i).expect("entry");
        let name = f.name().to_owned();
        let mut data = Vec::new();
        f.read_to_end(&mut data).expect("read");
        if i == index
            && let Some(e) = edit.take()
        {
            data = e(&data);
        }
        zout.start_file(name, zip::write::SimpleFileOptions::default()).expect("start");
        zout.write_all(&data).expect("write");
    }
    zout.finish().expect("finish").into_inner()
}

#[test]
fn demo_files_survive_mutations_and_the_corpus_is_refused() {
    memory_cap();
    let good = std::fs::read(repo().join("assets/demos/pick-easy.npz")).expect("bundled demos");
    let entries = zip::ZipArchive::new(Cursor::new(&good[..])).expect("zip").len();
    let load = |b: &Vec<u8>| crisp_expert::DemoSet::from_npz_bytes("case.npz", b, None).is_ok();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let raw: Vec<Vec<u8>> = (0..CASES).map(|_| mutate(&mut rng, &good)).collect();
    survive("npz, whole file", raw, load);
    // Inside the archive: each array's .npy header and data, re-zipped so the zip layer passes.
    let inner: Vec<Vec<u8>> = (0..CASES * 2)
        .map(|_| {
            let index = rng.random_range(0..entries);
            let seed = rng.random();
            with_entry(&good, index, |data| {
                let mut r = ChaCha8Rng::seed_from_u64(seed);
                // A version-1 .npy header: magic, version, a 2-byte length, then a Python dict
                // in ASCII holding the dtype and the shape.
                let text_end = 10 + usize::from(u16::from_le_bytes([data[8], data[9]]));
                if r.random_bool(0.5) {
                    // The dict as text: a dimension becomes huge, zero or negative.
                    let dict = mutate_text(&mut r, &String::from_utf8_lossy(&data[10..text_end]));
                    let mut out = data[..8].to_vec();
                    out.extend_from_slice(&u16::try_from(dict.len()).unwrap_or(u16::MAX).to_le_bytes());
                    out.extend_from_slice(dict.as_bytes());
                    out.extend_from_slice(&data[text_end..]);
                    out
                } else {
                    let mut head = mutate(&mut r, &data[..text_end]);
                    head.extend_from_slice(&data[text_end..]);
                    head
                }
            })
        })
        .collect();
    survive("npz, one array", inner, load);
    for (path, bytes) in corpus("npz") {
        let err = crisp_expert::DemoSet::from_npz_bytes(&path, &bytes, None).expect_err("a corpus file is refused");
        assert!(err.to_string().contains(&*path.file_name().expect("name").to_string_lossy()), "{err}");
    }
}

#[test]
fn policy_files_survive_mutations_and_the_corpus_is_refused() {
    memory_cap();
    let good = std::fs::read(repo().join("assets/primitives/maze-easy-crisp-irl.safetensors")).expect("bundled primitive");
    // The safetensors header: 8 bytes of length, then JSON (shapes, offsets, our metadata).
    let header_end = 8 + usize::try_from(u64::from_le_bytes(good[..8].try_into().expect("8 bytes"))).expect("header length");
    let load = |b: &Vec<u8>| crisp::primitive::TrainedPrimitive::from_bytes("case.safetensors", b).is_ok();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let cases: Vec<Vec<u8>> = (0..CASES * 2)
        .map(|_| {
            let mut head = mutate(&mut rng, &good[..header_end]);
            if rng.random_bool(0.5) {
                // A text mutation of the JSON keeps it parseable more often: numbers go extreme.
                let text = String::from_utf8_lossy(&good[8..header_end]).into_owned();
                let edited = mutate_text(&mut rng, &text).into_bytes();
                head = (edited.len() as u64).to_le_bytes().to_vec();
                head.extend_from_slice(&edited);
            }
            head.extend_from_slice(&good[header_end..]);
            head
        })
        .collect();
    survive("policy file", cases, load);
    for (path, bytes) in corpus("policy") {
        let err = crisp::primitive::TrainedPrimitive::from_bytes(&path.display().to_string(), &bytes).expect_err("a corpus file is refused");
        assert!(err.to_string().contains(&*path.file_name().expect("name").to_string_lossy()), "{err}");
    }
}

#[test]
fn configs_and_run_histories_survive_mutations_and_the_corpus_is_refused() {
    memory_cap();
    let base = crisp::config::TrainConfig::default();
    let good = base.to_toml().expect("toml");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let cases: Vec<Vec<u8>> = (0..CASES * 2).map(|_| mutate_text(&mut rng, &good).into_bytes()).collect();
    survive("config", cases, |b: &Vec<u8>| {
        let text = String::from_utf8_lossy(b);
        // A config that reads has passed validation; building its trainer must not panic either
        // for the fields that size things (checked by validate's bounds).
        crisp::config::TrainConfig::from_toml(&text, &base).is_ok_and(|c| c.validate().is_ok())
    });
    for (path, bytes) in corpus("config") {
        let text = String::from_utf8_lossy(&bytes);
        // Refused when read, or by the validation every trainer runs before it builds anything.
        let refused = crisp::config::TrainConfig::from_toml(&text, &base).map_or(true, |c| c.validate().is_err());
        assert!(refused, "{} is refused", path.display());
    }

    let history = std::fs::read_to_string(repo().join("assets/runs/maze-crisp-irl-seed0.jsonl")).expect("bundled run");
    // A few lines are enough: each case mutates the whole text.
    let short: String = history.lines().take(12).collect::<Vec<_>>().join("\n");
    let cases: Vec<Vec<u8>> = (0..CASES).map(|_| mutate_text(&mut rng, &short).into_bytes()).collect();
    survive("history.jsonl", cases, |b: &Vec<u8>| crisp::history::RunHistory::from_jsonl("case.jsonl", &String::from_utf8_lossy(b)).is_ok());
    for (path, bytes) in corpus("history") {
        assert!(crisp::history::RunHistory::from_jsonl(&path.display().to_string(), &String::from_utf8_lossy(&bytes)).is_err(), "{} is refused", path.display());
    }
}

#[test]
fn checkpoints_survive_mutated_state_and_buffers() {
    memory_cap();
    // The smoke preset's small networks, two demos: every part of a CRISP checkpoint, quickly.
    let config = crisp::config::TrainConfig::smoke().with(|w| {
        w.method = crisp::config::Method::CrispIrl;
        w.task.demo_count = Some(2);
    });
    let mut trainer = crisp::trainer::Trainer::new(config).expect("trainer");
    trainer.step_epoch().expect("epoch");
    let dir = tempfile::tempdir().expect("tempdir");
    let ckpt = trainer.save_in_run(&dir.path().join("run")).expect("checkpoint");
    let files = ["state.json", "buffers.safetensors", "weights.safetensors"];
    let originals: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(ckpt.join(f)).expect("file")).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    // Trainers take a while to build: fewer cases, each file in turn.
    let cases: Vec<(usize, Vec<u8>)> = (0..CASES / 2)
        .map(|k| {
            let which = k % files.len();
            let bytes = if which == 0 { mutate_text(&mut rng, &String::from_utf8_lossy(&originals[0])).into_bytes() } else { mutate(&mut rng, &originals[which]) };
            (which, bytes)
        })
        .collect();
    let mut k = 0;
    let (ok, err) = survive("checkpoint", cases, |(which, bytes)| {
        k += 1;
        let case = dir.path().join(format!("case-{k}"));
        copy_dir(&ckpt, &case);
        std::fs::write(case.join(files[*which]), bytes).expect("write");
        let loaded = crisp::trainer::Trainer::from_checkpoint(&case).is_ok();
        let _ = std::fs::remove_dir_all(&case);
        loaded
    });
    assert!(err > 0 && ok + err == CASES / 2, "{ok} loaded, {err} refused");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("dir");
    for e in std::fs::read_dir(from).expect("read") {
        let e = e.expect("entry");
        let target = to.join(e.file_name());
        if e.path().is_dir() { copy_dir(&e.path(), &target) } else { std::fs::copy(e.path(), &target).map(|_| ()).expect("copy") }
    }
}

/// Writes the crafted files of `tests/corpus/` (run with `--ignored` to regenerate them): each
/// one reproduces an input that once crashed a loader or could force a huge allocation.
#[test]
#[ignore = "writes tests/corpus/; run with --ignored to regenerate it"]
fn write_the_corpus() {
    let root = repo().join("tests/corpus");
    let write = |dir: &str, name: &str, bytes: &[u8]| {
        std::fs::create_dir_all(root.join(dir)).expect("dir");
        std::fs::write(root.join(dir).join(name), bytes).expect("write");
    };
    // Demo files: a small valid set, then one array replaced.
    let good = std::fs::read(repo().join("assets/demos/pick-easy.npz")).expect("bundled demos");
    let names: Vec<String> = {
        let mut z = zip::ZipArchive::new(Cursor::new(&good[..])).expect("zip");
        (0..z.len()).map(|i| z.by_index(i).expect("entry").name().to_owned()).collect()
    };
    let index = |n: &str| names.iter().position(|x| x == n).expect("array");
    let npy = |dict: &str| {
        let mut header = dict.to_owned();
        while !(10 + header.len() + 1).is_multiple_of(64) {
            header.push(' ');
        }
        header.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&u16::try_from(header.len()).expect("short").to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out
    };
    write("npz", "shape-overflows.npz", &with_entry(&good, index("observations.npy"), |_| npy("{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296, 2), }")));
    write("npz", "actions-t-max.npz", &with_entry(&good, index("actions.npy"), |_| npy("{'descr': '<f4', 'fortran_order': False, 'shape': (1, 18446744073709551615, 0), }")));
    write("npz", "shape-without-data.npz", &with_entry(&good, index("observations.npy"), |_| npy("{'descr': '<f4', 'fortran_order': False, 'shape': (1000000, 1000, 1000), }")));
    write("npz", "truncated.npz", &good[..good.len() / 2]);
    let mut bomb = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated).compression_level(Some(9));
    bomb.start_file("format_version.npy", opts).expect("start");
    bomb.write_all(&vec![0_u8; 150 << 20]).expect("zeros");
    write("npz", "zip-bomb.npz", &bomb.finish().expect("finish").into_inner());

    // Policy files: a tiny trainer's policy with its metadata edited.
    let net = crisp_learn::sac::SacConfig { hidden: vec![8], ..crisp_learn::sac::SacConfig::default() };
    let trainer = crisp::trainer::Trainer::new(crisp::config::TrainConfig::default().with(|w| {
        w.method = crisp::config::Method::Hier;
        w.high = net.clone();
        w.low = net;
    }))
    .expect("trainer");
    let policy = trainer.primitive().to_bytes().expect("bytes");
    let tampered = |edit: &dyn Fn(&mut crisp_learn::checkpoint::Archive)| {
        let mut a = crisp_learn::checkpoint::Archive::from_single_file("policy", &policy).expect("reads");
        edit(&mut a);
        a.to_single_file().expect("bytes")
    };
    let hidden = |h: serde_json::Value| {
        move |a: &mut crisp_learn::checkpoint::Archive| {
            let mut v: serde_json::Value = a.state("low.policy").expect("stored");
            v[0]["hidden"] = h.clone();
            a.put_state("low.policy", &v);
        }
    };
    write("policy", "hidden-zero.safetensors", &tampered(&hidden(serde_json::json!([0]))));
    write("policy", "hidden-huge.safetensors", &tampered(&hidden(serde_json::json!([100_000, 100_000]))));
    write(
        "policy",
        "std-short.safetensors",
        &tampered(&|a| {
            let mut v: serde_json::Value = a.state("primitive").expect("stored");
            v["obs_norm"]["std"].as_array_mut().expect("std").truncate(2);
            a.put_state("primitive", &v);
        }),
    );
    write(
        "policy",
        "raw-clip-negative.safetensors",
        &tampered(&|a| {
            let mut v: serde_json::Value = a.state("primitive").expect("stored");
            v["goal_norm"]["config"]["raw_clip"] = serde_json::json!(-1.0);
            a.put_state("primitive", &v);
        }),
    );
    write(
        "policy",
        "weight-infinite.safetensors",
        &tampered(&|a| {
            if let Some(crisp_learn::checkpoint::Array::F32 { data, .. }) = a.weights.get_mut("low.actor.0.weight") {
                data[0] = f32::INFINITY;
            }
        }),
    );
    write("policy", "truncated.safetensors", &policy[..policy.len() / 2]);

    // Configs that once passed validation and then panicked or aborted.
    for (name, text) in [
        ("low-hidden-zero.toml", "[low]\nhidden = [0]\n"),
        ("high-hidden-huge.toml", "[high]\nhidden = [100000, 100000]\n"),
        ("raw-clip-negative.toml", "[normalizer]\nraw_clip = -1.0\n"),
        ("clip-nan.toml", "[normalizer]\nclip = nan\n"),
        ("batch-huge.toml", "[budget]\nbatch_size = 18446744073709551615\n"),
        ("train-instances-huge.toml", "[task]\ntrain_instances = 18446744073709551615\n"),
        ("lr-negative.toml", "[low]\nactor_lr = -0.001\n"),
    ] {
        write("config", name, format!("version = 2\n{text}").as_bytes());
    }
    // Run histories.
    write("history", "not-json.jsonl", b"{\"epoch\": 1, \"metrics\": \n");
    write("history", "binary.jsonl", &[0xff, 0xfe, 0x00, 0x7b]);
}
