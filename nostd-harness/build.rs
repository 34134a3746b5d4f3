fn main() {
    // No C runtime, no libc: the binary supplies _start and talks to the kernel directly.
    println!("cargo::rustc-link-arg-bins=-nostartfiles");
    println!("cargo::rustc-link-arg-bins=-nostdlib");
    println!("cargo::rustc-link-arg-bins=-static");
    println!("cargo::rerun-if-env-changed=MOW_HARNESS_BLOB");
    println!("cargo::rerun-if-env-changed=MOW_HARNESS_SIGNED_BLOB");
    println!("cargo::rerun-if-env-changed=MOW_HARNESS_PUBLIC_KEY");
    println!("cargo::rerun-if-env-changed=MOW_HARNESS_SET_BLOB");
}
