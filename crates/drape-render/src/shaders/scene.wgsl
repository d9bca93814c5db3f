// Drape's scene shaders. Coordinates: world space, y up. Shading is done in linear RGB and
// encoded to sRGB by `output` (the target is plain 8-bit, so the bytes are the same whether
// the frame is read back to a PNG or shown by egui).

struct Globals {
    view_proj: mat4x4<f32>,
    camera_pos: vec4<f32>,
    light_pos: vec4<f32>,
    // rgb = colour × intensity
    light_color: vec4<f32>,
    // width, height in pixels, point size in pixels, unused
    viewport: vec4<f32>,
    // height, cell size, unused, unused
    ground: vec4<f32>,
    solid_color: vec4<f32>,
    back_tint: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;
@group(1) @binding(0) var cloth_texture: texture_2d<f32>;
@group(1) @binding(1) var cloth_sampler: sampler;

// Blinn-Phong with a point light; `gloss` scales the highlight (cloth is nearly matte).
fn shade(albedo: vec3<f32>, position: vec3<f32>, normal: vec3<f32>, gloss: f32) -> vec3<f32> {
    let to_light = globals.light_pos.xyz - position;
    let l = normalize(to_light);
    let v = normalize(globals.camera_pos.xyz - position);
    let h = normalize(l + v);
    let distance2 = max(dot(to_light, to_light), 0.01);
    let falloff = 1.5 / (1.0 + 0.05 * distance2);
    let diffuse = max(dot(normal, l), 0.0);
    let specular = pow(max(dot(normal, h), 0.0), 8.0 + 40.0 * gloss) * 0.25 * gloss;
    let ambient = 0.12;
    let color = albedo * (ambient + diffuse * globals.light_color.rgb * falloff) + specular * globals.light_color.rgb * falloff;
    return tone_map(color);
}

// sRGB transfer function (IEC 61966-2-1) applied to a linear colour with alpha.
fn output(c: vec4<f32>) -> vec4<f32> {
    let x = clamp(c.rgb, vec3<f32>(0.0), vec3<f32>(1.0));
    let low = x * 12.92;
    let high = 1.055 * pow(x, vec3<f32>(1.0 / 2.4)) - 0.055;
    return vec4<f32>(select(high, low, x <= vec3<f32>(0.0031308)), c.a);
}

// Exponential tone map: linear below about 0.3, rolling off smoothly instead of clipping.
fn tone_map(c: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(1.0) - exp(-c);
}

// ---- lit meshes (cloth and sphere) ----

struct MeshIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
};

struct MeshOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
};

@vertex
fn vs_mesh(v: MeshIn) -> MeshOut {
    var out: MeshOut;
    out.clip = globals.view_proj * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.uv = v.uv;
    return out;
}

@fragment
fn fs_cloth(in: MeshOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(in.normal);
    var albedo = textureSample(cloth_texture, cloth_sampler, in.uv).rgb;
    if !front {
        // The back face is lit from its own side and tinted so that it reads as the back.
        n = -n;
        albedo = albedo * globals.back_tint.rgb;
    }
    return output(vec4<f32>(shade(albedo, in.world, n, 0.15), 1.0));
}

@fragment
fn fs_solid(in: MeshOut) -> @location(0) vec4<f32> {
    return output(vec4<f32>(shade(globals.solid_color.rgb, in.world, normalize(in.normal), 1.0), 1.0));
}

// ---- coloured lines (springs, gizmos) ----

struct LineIn {
    @location(0) position: vec3<f32>,
    @location(1) color: vec4<f32>,
};

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_line(v: LineIn) -> LineOut {
    var out: LineOut;
    out.clip = globals.view_proj * vec4<f32>(v.position, 1.0);
    out.color = v.color;
    return out;
}

@fragment
fn fs_line(in: LineOut) -> @location(0) vec4<f32> {
    return output(in.color);
}

// ---- round billboards (particles, light and wind-source gizmos) ----

struct PointIn {
    @location(0) position: vec3<f32>,
    @location(1) color: vec4<f32>,
    @location(2) size: f32,
};

struct PointOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
    @location(1) corner: vec2<f32>,
};

@vertex
fn vs_point(@builtin(vertex_index) vertex: u32, p: PointIn) -> PointOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let corner = corners[vertex];
    var clip = globals.view_proj * vec4<f32>(p.position, 1.0);
    let pixels = p.size * globals.viewport.z;
    clip = vec4<f32>(clip.xy + corner * pixels / globals.viewport.xy * clip.w, clip.zw);
    var out: PointOut;
    out.clip = clip;
    out.color = p.color;
    out.corner = corner;
    return out;
}

@fragment
fn fs_point(in: PointOut) -> @location(0) vec4<f32> {
    let r = length(in.corner);
    if r > 1.0 {
        discard;
    }
    let rim = smoothstep(0.7, 1.0, r);
    return output(vec4<f32>(in.color.rgb * (1.0 - 0.45 * rim), in.color.a));
}

// ---- the ground: a large quad with a procedural checker and grid ----

struct GroundOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
};

@vertex
fn vs_ground(@builtin(vertex_index) vertex: u32) -> GroundOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(1.0, -1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(-1.0, 1.0), vec2<f32>(1.0, 1.0),
    );
    let c = corners[vertex] * 40.0;
    let world = vec3<f32>(c.x, globals.ground.x, c.y);
    var out: GroundOut;
    out.clip = globals.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    return out;
}

@fragment
fn fs_ground(in: GroundOut) -> @location(0) vec4<f32> {
    let cell = globals.ground.y;
    let p = in.world.xz / cell;
    let checker = (i32(floor(p.x)) + i32(floor(p.y))) & 1;
    var albedo = select(vec3<f32>(0.42, 0.44, 0.47), vec3<f32>(0.33, 0.35, 0.38), checker == 1);
    // Anti-aliased grid lines every cell.
    let w = fwidth(p);
    let g = abs(fract(p - 0.5) - 0.5) / max(w, vec2<f32>(1e-4));
    let line = 1.0 - min(min(g.x, g.y), 1.0);
    albedo = mix(albedo, vec3<f32>(0.6, 0.62, 0.66), line * 0.6);
    let lit = shade(albedo, in.world, vec3<f32>(0.0, 1.0, 0.0), 0.0);
    let distance = length(in.world.xz - globals.camera_pos.xz);
    let fade = clamp(1.0 - (distance - 8.0) / 20.0, 0.0, 1.0);
    return output(vec4<f32>(lit, fade));
}
