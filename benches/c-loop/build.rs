fn main() {
    println!("cargo:rerun-if-changed=src/rk4.c");
    cc::Build::new()
        .file("src/rk4.c")
        .opt_level(3)
        .flag_if_supported("-march=x86-64")
        .compile("qcar_cref");
}
