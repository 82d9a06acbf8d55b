//! Packaging without cargo: archives have the FMI layout, carry the generated description with
//! its GUID, are byte-for-byte reproducible, and leave no temporary files behind.

use std::io::Read;

use ipm::unit::UnitKind;
use ipm_fmu::package::{fmu_file_name, guid, model_description, package_all};

fn entries(path: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let file = std::fs::File::open(path).expect("open fmu");
    let mut zip = zip::ZipArchive::new(file).expect("zip");
    (0..zip.len())
        .map(|i| {
            let mut f = zip.by_index(i).expect("entry");
            let mut data = Vec::new();
            f.read_to_end(&mut data).expect("read entry");
            (f.name().to_string(), data)
        })
        .collect()
}

#[test]
fn archives_are_reproducible_and_laid_out_as_fmi_requires() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let lib = tmp.path().join("libfake.so");
    std::fs::write(&lib, b"\x7fELF not really a library").expect("fake library");
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let written = package_all(&lib, &a).expect("package a");
    package_all(&lib, &b).expect("package b");
    assert_eq!(written.len(), UnitKind::ALL.len());
    for kind in UnitKind::ALL {
        let name = fmu_file_name(kind);
        let (pa, pb) = (a.join(&name), b.join(&name));
        assert_eq!(
            std::fs::read(&pa).expect("a"),
            std::fs::read(&pb).expect("b"),
            "{name} is reproducible"
        );
        let files = entries(&pa);
        let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
        let binary = format!("binaries/linux64/{}.so", kind.identifier());
        assert_eq!(names, ["modelDescription.xml", binary.as_str()]);
        let xml = String::from_utf8(files[0].1.clone()).expect("utf-8 xml");
        assert_eq!(xml, model_description(kind));
        assert!(xml.contains(&format!("guid=\"{}\"", guid(kind))));
        assert_eq!(files[1].1, b"\x7fELF not really a library");
    }
    // Only the seven FMUs: the temporary files were renamed, none is left behind.
    let mut left: Vec<String> = std::fs::read_dir(&a)
        .expect("list")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left.len(), 7, "{left:?}");
    assert!(left.contains(&"WalkingEngine.fmu".to_string()));
    assert!(left
        .iter()
        .all(|n| n.ends_with(".fmu") && !n.starts_with('.')));
}

#[test]
fn a_missing_library_is_an_error_naming_it() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let err = package_all(&tmp.path().join("nope.so"), tmp.path()).expect_err("no library");
    assert!(err.to_string().contains("nope.so"), "{err}");
}

#[test]
fn the_root_model_description_is_the_generated_walking_engine_description() {
    let path = ipm_fmu::package::root_description_path();
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == ipm_fmu::package::root_description(),
        "{} is not what the code generates; regenerate it with \
         `cargo run -- fmu --write-root-description` and commit it",
        path.display()
    );
    assert!(checked_in.contains(r#"modelIdentifier="WalkingEngine""#));
    assert!(checked_in.contains(&guid(UnitKind::WalkingEngine)));
}
