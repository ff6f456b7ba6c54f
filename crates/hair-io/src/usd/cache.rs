//! A whole simulation as one USD stage: curves with time-sampled `points`,
//! written as `.usdc` (binary) or `.usda` (text) through `openusd`.
//!
//! Layout of the stage (metres, Y up, `metersPerUnit = 1`):
//!
//! ```text
//! ( defaultPrim = "hair", upAxis = "Y", metersPerUnit = 1,
//!   timeCodesPerSecond = fps, framesPerSecond = fps, startTimeCode, endTimeCode )
//! def Xform "hair"
//!     def BasisCurves "curves"      type, basis, wrap, curveVertexCounts, widths (vertex)
//!                                   points, velocities, extent: one sample per frame
//!     def Xform "head"              xformOp:transform: one sample per frame (optional)
//!         def Mesh "mesh"           points, faceVertexCounts, faceVertexIndices
//! ```
//!
//! `widths` use `vertex` interpolation, never `varying` (which OpenUSD's
//! own imaging miscounts on pinned curves). Time codes are frame numbers.
//! Samples are kept in memory until [`UsdCache::write`], because the
//! library writes a layer whole. The bytes are a function of what was
//! added: paths are written sorted and fields in the order authored.

use std::io::{Cursor, Write};
use std::path::Path;

use hair_core::{Aabb, TriangleMesh, Vec3};
use openusd::sdf::{self, ChildrenKey, FieldKey, SpecType, Specifier, Value, Variability};
use openusd::{gf, tf};

use super::UsdCurveBasis;
use super::stage::chain;
use crate::{ErrorKind, IoError, Location};

/// Binary or text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UsdLayerFormat {
    /// `.usdc` (the crate format): compact, what caches ship as.
    Usdc,
    /// `.usda` text.
    Usda,
}

impl UsdLayerFormat {
    /// The format of a file name (`.usda` text; `.usdc` and `.usd` binary).
    pub fn of_path(path: &Path) -> Option<Self> {
        match crate::extension(path).as_str() {
            "usda" => Some(Self::Usda),
            "usdc" | "usd" => Some(Self::Usdc),
            _ => None,
        }
    }
}

/// Options of a [`UsdCache`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UsdCacheOptions {
    /// `timeCodesPerSecond` and `framesPerSecond`: the scene's frame rate.
    pub frames_per_second: f64,
    /// How renderers read the curves.
    pub basis: UsdCurveBasis,
}

/// A stage being filled frame by frame; see the module documentation.
pub struct UsdCache {
    counts: Vec<i32>,
    vertex_count: usize,
    widths: Vec<f32>,
    options: UsdCacheOptions,
    points: Vec<(f64, Value)>,
    velocities: Vec<(f64, Value)>,
    extents: Vec<(f64, Value)>,
    head: Option<(TriangleMesh, Vec<(f64, Value)>)>,
}

fn vec3f(v: &Vec3) -> gf::Vec3f {
    gf::Vec3f {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn err(path: &Path, reason: String) -> IoError {
    IoError::new(
        path,
        Location::File,
        ErrorKind::Usd {
            prim: "/hair".into(),
            reason,
        },
    )
}

impl UsdCache {
    /// A cache of curves split by `strand_offsets` (`strands + 1` entries),
    /// each `width_m` wide per strand (`widths.len()` = strands).
    pub fn new(strand_offsets: &[u32], widths: &[f32], options: UsdCacheOptions) -> Self {
        let counts: Vec<i32> = strand_offsets.windows(2).map(|w| (w[1] - w[0]) as i32).collect();
        let vertex_count = strand_offsets.last().copied().unwrap_or(0) as usize;
        let mut per_vertex = Vec::with_capacity(vertex_count);
        for (w, &n) in widths.iter().zip(&counts) {
            per_vertex.extend(std::iter::repeat_n(*w, n as usize));
        }
        Self {
            counts,
            vertex_count,
            widths: per_vertex,
            options,
            points: Vec::new(),
            velocities: Vec::new(),
            extents: Vec::new(),
            head: None,
        }
    }

    /// Curves and vertices per sample.
    pub fn shape(&self) -> (usize, usize) {
        (self.counts.len(), self.vertex_count)
    }

    /// Frames added so far.
    pub fn frames(&self) -> usize {
        self.points.len()
    }

    /// Adds the curves at time code `frame` (metres), with their velocities
    /// (m/s) for motion blur. Frames must be added in increasing order; the
    /// vertex count must be the topology's.
    pub fn add_frame(
        &mut self,
        frame: f64,
        positions: &[Vec3],
        velocities: Option<&[Vec3]>,
    ) -> Result<(), String> {
        if positions.len() != self.vertex_count || velocities.is_some_and(|v| v.len() != self.vertex_count) {
            return Err(format!(
                "frame {frame}: {} positions for {} vertices",
                positions.len(),
                self.vertex_count
            ));
        }
        if self.points.last().is_some_and(|(t, _)| *t >= frame) {
            return Err(format!("frame {frame} is not after the frame before it"));
        }
        self.points
            .push((frame, Value::Vec3fVec(positions.iter().map(vec3f).collect())));
        if let Some(v) = velocities {
            self.velocities
                .push((frame, Value::Vec3fVec(v.iter().map(vec3f).collect())));
        }
        let b = Aabb::from_points(positions);
        // Widths are part of the extent a renderer culls with.
        let r = self.widths.iter().copied().fold(0.0f32, f32::max) * 0.5;
        let pad = Vec3::new(r, r, r);
        let ext = if b.is_empty() {
            vec![gf::Vec3f::default(); 2]
        } else {
            vec![vec3f(&(b.min - pad)), vec3f(&(b.max + pad))]
        };
        self.extents.push((frame, Value::Vec3fVec(ext)));
        Ok(())
    }

    /// Adds a rigid head: `mesh` in its rest pose and its local-to-world
    /// transform per time code (row-major, row vectors as USD writes them,
    /// translation in the last row).
    pub fn set_head(&mut self, mesh: TriangleMesh, transforms: Vec<(f64, [f64; 16])>) {
        let samples = transforms
            .into_iter()
            .map(|(t, m)| (t, Value::Matrix4d(gf::Matrix4d(m))))
            .collect();
        self.head = Some((mesh, samples));
    }

    fn layer(self) -> sdf::Data {
        let mut data = sdf::Data::new();
        let first = self.points.first().map_or(0.0, |s| s.0);
        let last = self.points.last().map_or(0.0, |s| s.0);
        let fps = self.options.frames_per_second;
        let root = data.create_spec(sdf::Path::abs_root(), SpecType::PseudoRoot);
        root.add(FieldKey::DefaultPrim, Value::Token("hair".into()));
        root.add("upAxis", Value::Token("Y".into()));
        root.add("metersPerUnit", Value::Double(1.0));
        root.add(FieldKey::StartTimeCode, Value::Double(first));
        root.add(FieldKey::EndTimeCode, Value::Double(last));
        root.add(FieldKey::TimeCodesPerSecond, Value::Double(fps));
        root.add(FieldKey::FramesPerSecond, Value::Double(fps));
        root.add(ChildrenKey::PrimChildren, Value::TokenVec(vec!["hair".into()]));

        let mut children: Vec<tf::Token> = vec!["curves".into()];
        if self.head.is_some() {
            children.push("head".into());
        }
        prim(&mut data, "/hair", "Xform", children, &[]);

        let mut props = vec!["type", "curveVertexCounts", "widths", "points", "extent"];
        if self.options.basis == UsdCurveBasis::BsplinePinned {
            props.splice(1..1, ["basis", "wrap"]);
        }
        if !self.velocities.is_empty() {
            props.push("velocities");
        }
        prim(&mut data, "/hair/curves", "BasisCurves", vec![], &props);
        let c = "/hair/curves";
        match self.options.basis {
            UsdCurveBasis::Linear => uniform_token(&mut data, c, "type", "linear"),
            UsdCurveBasis::BsplinePinned => {
                uniform_token(&mut data, c, "type", "cubic");
                uniform_token(&mut data, c, "basis", "bspline");
                uniform_token(&mut data, c, "wrap", "pinned");
            }
        }
        attr(
            &mut data,
            c,
            "curveVertexCounts",
            "int[]",
            Value::IntVec(self.counts),
            None,
        );
        attr(
            &mut data,
            c,
            "widths",
            "float[]",
            Value::FloatVec(self.widths),
            Some("vertex"),
        );
        sampled(&mut data, c, "points", "point3f[]", self.points);
        sampled(&mut data, c, "extent", "float3[]", self.extents);
        if !self.velocities.is_empty() {
            sampled(&mut data, c, "velocities", "vector3f[]", self.velocities);
        }

        if let Some((mesh, transforms)) = self.head {
            prim(
                &mut data,
                "/hair/head",
                "Xform",
                vec!["mesh".into()],
                &["xformOp:transform", "xformOpOrder"],
            );
            sampled(
                &mut data,
                "/hair/head",
                "xformOp:transform",
                "matrix4d",
                transforms,
            );
            let order = Value::TokenVec(vec!["xformOp:transform".into()]);
            attr(&mut data, "/hair/head", "xformOpOrder", "token[]", order, None);
            set_uniform(&mut data, "/hair/head", "xformOpOrder");
            let m = "/hair/head/mesh";
            prim(
                &mut data,
                m,
                "Mesh",
                vec![],
                &[
                    "faceVertexCounts",
                    "faceVertexIndices",
                    "points",
                    "extent",
                    "subdivisionScheme",
                ],
            );
            let counts = vec![3; mesh.triangles.len()];
            let indices: Vec<i32> = mesh.triangles.iter().flatten().map(|&i| i as i32).collect();
            attr(
                &mut data,
                m,
                "faceVertexCounts",
                "int[]",
                Value::IntVec(counts),
                None,
            );
            attr(
                &mut data,
                m,
                "faceVertexIndices",
                "int[]",
                Value::IntVec(indices),
                None,
            );
            let pts = Value::Vec3fVec(mesh.vertices.iter().map(vec3f).collect());
            attr(&mut data, m, "points", "point3f[]", pts, None);
            let b = mesh.bounds();
            let ext = Value::Vec3fVec(vec![vec3f(&b.min), vec3f(&b.max)]);
            attr(&mut data, m, "extent", "float3[]", ext, None);
            uniform_token(&mut data, m, "subdivisionScheme", "none");
        }
        data
    }

    /// The stage as bytes in `format`; `name` names it in errors.
    pub fn to_bytes(self, format: UsdLayerFormat, name: &Path) -> Result<Vec<u8>, IoError> {
        let data = self.layer();
        let mut out = Cursor::new(Vec::new());
        match format {
            UsdLayerFormat::Usdc => openusd::usdc::CrateWriter::write(&data, &mut out),
            UsdLayerFormat::Usda => openusd::usda::TextWriter::write(&data, &mut out),
        }
        .map_err(|e| err(name, format!("cannot encode the stage: {}", chain(&e))))?;
        match format {
            UsdLayerFormat::Usdc => super::crate_fix::children_as_token_vectors(&out.into_inner())
                .map_err(|e| err(name, format!("cannot re-encode the crate file's children: {e}"))),
            UsdLayerFormat::Usda => Ok(out.into_inner()),
        }
    }

    /// Writes the stage to `path` (format by extension: `.usda` text,
    /// `.usdc`/`.usd` binary) through a temporary file renamed into place,
    /// so a reader never sees half a cache.
    pub fn write(self, path: &Path) -> Result<(), IoError> {
        let format = UsdLayerFormat::of_path(path).ok_or_else(|| {
            IoError::new(
                path,
                Location::File,
                ErrorKind::UnknownFormat("a USD cache is .usdc, .usd or .usda".into()),
            )
        })?;
        let bytes = self.to_bytes(format, path)?;
        write_replacing(path, &bytes)
    }
}

/// Writes `bytes` to a temporary file next to `path` and renames it over
/// `path`.
pub(crate) fn write_replacing(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let io = |e: std::io::Error| IoError::new(path, Location::File, e.into());
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

fn path(p: &str) -> sdf::Path {
    sdf::Path::new(p).expect("the cache's own prim paths are valid")
}

fn prim(data: &mut sdf::Data, at: &str, ty: &str, children: Vec<tf::Token>, props: &[&str]) {
    let spec = data.create_spec(path(at), SpecType::Prim);
    spec.add(FieldKey::Specifier, Value::Specifier(Specifier::Def));
    spec.add(FieldKey::TypeName, Value::Token(ty.into()));
    if !children.is_empty() {
        spec.add(ChildrenKey::PrimChildren, Value::TokenVec(children));
    }
    if !props.is_empty() {
        let props = props.iter().map(|&p| tf::Token::from(p)).collect();
        spec.add(ChildrenKey::PropertyChildren, Value::TokenVec(props));
    }
}

fn attr_spec<'a>(data: &'a mut sdf::Data, prim: &str, name: &str, ty: &str) -> &'a mut sdf::SpecData {
    let p = path(prim)
        .append_property(name)
        .expect("the cache's own property names are valid");
    let spec = data.create_spec(p, SpecType::Attribute);
    spec.add(FieldKey::TypeName, Value::Token(ty.into()));
    spec.add(FieldKey::Custom, Value::Bool(false));
    spec
}

fn attr(data: &mut sdf::Data, prim: &str, name: &str, ty: &str, value: Value, interpolation: Option<&str>) {
    let spec = attr_spec(data, prim, name, ty);
    spec.add(FieldKey::Default, value);
    if let Some(i) = interpolation {
        spec.add("interpolation", Value::Token(i.into()));
    }
}

fn set_uniform(data: &mut sdf::Data, prim: &str, name: &str) {
    let p = path(prim).append_property(name).expect("valid property");
    if let Some(spec) = data.spec_mut(&p) {
        spec.add(FieldKey::Variability, Value::Variability(Variability::Uniform));
    }
}

fn uniform_token(data: &mut sdf::Data, prim: &str, name: &str, value: &str) {
    attr(data, prim, name, "token", Value::Token(value.into()), None);
    set_uniform(data, prim, name);
}

fn sampled(data: &mut sdf::Data, prim: &str, name: &str, ty: &str, samples: Vec<(f64, Value)>) {
    let spec = attr_spec(data, prim, name, ty);
    spec.add(FieldKey::TimeSamples, Value::TimeSamples(samples));
}
