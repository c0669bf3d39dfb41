//! The committed C header is what cbindgen generates from the ABI code.

use std::path::Path;

#[test]
fn header_matches_the_code() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).unwrap();
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .expect("cbindgen")
        .write(&mut generated);
    let generated = String::from_utf8(generated).unwrap();
    let path = dir.join("include/GearPair.h");
    if std::env::var_os("GEARPHASE_BLESS").is_some() {
        std::fs::create_dir_all(dir.join("include")).unwrap();
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).expect("fmu/include/GearPair.h");
    assert!(committed == generated, "fmu/include/GearPair.h is stale: GEARPHASE_BLESS=1 cargo test -p gearphase-fmu --test header");
    for f in [
        "fmi2Instantiate",
        "fmi2DoStep",
        "fmi2SerializeFMUstate",
        "fmi2GetRealStatus",
    ] {
        assert!(generated.contains(f), "{f} missing from the header");
    }
}
