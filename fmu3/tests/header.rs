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
    let path = dir.join("include/GearPair3.h");
    if std::env::var_os("GEARPHASE_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).expect("fmu3/include/GearPair3.h");
    assert!(
        committed == generated,
        "fmu3/include/GearPair3.h is stale: GEARPHASE_BLESS=1 cargo test -p gearphase-fmu3 --test header"
    );
    for f in [
        "fmi3InstantiateCoSimulation",
        "fmi3DoStep",
        "fmi3SerializeFMUState",
        "fmi3GetInt64",
        "fmi3GetNumberOfContinuousStates",
    ] {
        assert!(generated.contains(f), "{f} missing from the header");
    }
}
