struct Params {
    // @ui label="x" range=0..1
    so: f32,
}
@fragment fn fs_main() {}
