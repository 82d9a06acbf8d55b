//! Marks the Linux shared library NODELETE: hosts `dlclose` FMU binaries after freeing an
//! instance, and a library that later runs background threads (telemetry) must stay mapped.
fn main() {
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-z,nodelete");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
