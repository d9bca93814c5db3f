//! OBJ meshes: parsing never panics, and a parsed mesh either builds into a cloth or is
//! refused with an error.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(mut mesh) = drape_scene::mesh_file::parse_obj(data, "fuzz.obj") {
        mesh.mass = 1.0;
        let _ = mesh.build();
    }
});
