//! The adapter between this crate and `openusd`: a composed stage opened
//! from bytes already read through [`crate::input`], with every panic inside
//! the library caught, every error turned into an [`IoError`] naming the file
//! and the prim, and the stage's units and up axis turned into metres, Y up.
//!
//! Why an adapter, and what it works around in `openusd` 0.6.0:
//!
//! - The stage reads layers through an asset resolver; ours serves exactly
//!   one in-memory asset (the bytes the size caps let through), so the
//!   library never opens a file itself. A layer that sublayers or references
//!   another file is refused by name: one file is one groom.
//! - The library can panic on corrupt input (the mutation tests found it),
//!   so each call into it runs under [`guard`], which catches the unwind and
//!   silences the default panic message for that thread only.
//! - Not guarded: the crate reader allocates an array's announced count
//!   before reading it, so a `.usdc` whose count is corrupted to an absurd
//!   value aborts the process with an allocation failure.
//! - `Xformable` views exist only for typed prims and treat an op kind they
//!   do not know as the identity, silently. [`AnyXformable`] views any prim,
//!   and [`UsdStage::local_to_world`] refuses unknown op kinds.

use std::cell::Cell;
use std::io::{self, Cursor, Read, Seek, SeekFrom};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Once};

use hair_core::Vec3;
use openusd::schemas::geom::{Imageable, Xformable};
use openusd::usd::{Prim, SchemaBase, SchemaKind, Stage};
use openusd::{ar, gf, sdf};

use crate::{ErrorKind, IoError, Location};

/// The name the in-memory layer is served under; its extension picks the
/// parser (binary crate files by their magic, text otherwise).
fn layer_name(bytes: &[u8]) -> &'static str {
    if bytes.starts_with(b"PXR-USDC") {
        "input.usdc"
    } else {
        "input.usda"
    }
}

/// An error at `prim` (or `"/"` for the layer) of `path`.
pub(crate) fn usd_error(path: &Path, prim: &str, reason: impl Into<String>) -> IoError {
    IoError::new(
        path,
        Location::File,
        ErrorKind::Usd {
            prim: prim.to_string(),
            reason: reason.into(),
        },
    )
}

thread_local! {
    static IN_GUARD: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f`, turning a panic inside it into an error at `prim`. The default
/// panic hook would still print "thread panicked at ..." to stderr, so a hook
/// installed once stays quiet for threads inside a guard and hands every
/// other panic to the hook that was there before.
pub(crate) fn guard<T>(
    path: &Path,
    prim: &str,
    f: impl FnOnce() -> Result<T, IoError>,
) -> Result<T, IoError> {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !IN_GUARD.with(Cell::get) {
                previous(info);
            }
        }));
    });
    let outer = IN_GUARD.with(|g| g.replace(true));
    let result = catch_unwind(AssertUnwindSafe(f));
    IN_GUARD.with(|g| g.set(outer));
    result.unwrap_or_else(|payload| {
        let what = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown cause".into());
        Err(usd_error(
            path,
            prim,
            format!("the USD reader failed on this file ({what})"),
        ))
    })
}

/// The one asset the stage may read.
struct OneAsset {
    name: &'static str,
    bytes: Arc<[u8]>,
}

struct SharedBytes(Cursor<Arc<[u8]>>);

impl Read for SharedBytes {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.0.read(buf)
    }
}

impl Seek for SharedBytes {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.0.seek(pos)
    }
}

impl ar::Asset for SharedBytes {
    fn size(&self) -> io::Result<u64> {
        Ok(self.0.get_ref().len() as u64)
    }
}

impl ar::Resolver for OneAsset {
    fn create_identifier(&self, asset_path: &str, _anchor: Option<&ar::ResolvedPath>) -> String {
        asset_path.to_string()
    }

    fn resolve(&self, asset_path: &str) -> Option<ar::ResolvedPath> {
        (asset_path == self.name).then(|| ar::ResolvedPath::new(self.name))
    }

    fn resolve_for_new_asset(&self, _asset_path: &str) -> Option<ar::ResolvedPath> {
        None
    }

    fn open_asset(&self, resolved: &ar::ResolvedPath) -> io::Result<Box<dyn ar::Asset>> {
        if resolved.as_os_str() == self.name {
            Ok(Box::new(SharedBytes(Cursor::new(self.bytes.clone()))))
        } else {
            Err(io::Error::new(
                io::ErrorKind::NotFound,
                "only the file given is read",
            ))
        }
    }

    fn get_modification_timestamp(&self, _: &str, _: &ar::ResolvedPath) -> Option<std::time::SystemTime> {
        None
    }

    fn identity(&self) -> String {
        "hair-io-one-asset".into()
    }
}

/// A view of any prim as `Xformable` (the library's views exist only for
/// typed prims, but a `Scope` or an untyped `def` may carry ops too).
pub(crate) struct AnyXformable(pub Prim);

impl SchemaBase for AnyXformable {
    const KIND: SchemaKind = SchemaKind::ConcreteTyped;
    fn prim(&self) -> &Prim {
        &self.0
    }
}
impl Imageable for AnyXformable {}
impl Xformable for AnyXformable {}

/// The op kinds `openusd` composes; any other is refused rather than read as
/// the identity.
const KNOWN_OPS: [&str; 18] = [
    "translate",
    "translateX",
    "translateY",
    "translateZ",
    "scale",
    "scaleX",
    "scaleY",
    "scaleZ",
    "orient",
    "rotateX",
    "rotateY",
    "rotateZ",
    "rotateXYZ",
    "rotateYXZ",
    "rotateZXY",
    "rotateXZY",
    "rotateYZX",
    "rotateZYX",
];

/// A stage read from one file, with its unit conversion.
pub(crate) struct UsdStage {
    pub stage: Stage,
    pub path: PathBuf,
    /// `metersPerUnit` (0.01 when not authored, the UsdGeom fallback).
    pub meters_per_unit: f64,
    /// Whether `upAxis` is `Z` (`Y` when not authored).
    pub z_up: bool,
}

impl UsdStage {
    /// Opens the layer held in `bytes` (named `path` in errors). Call inside
    /// [`guard`].
    pub fn open(bytes: &[u8], path: &Path) -> Result<Self, IoError> {
        let name = layer_name(bytes);
        check_layer(bytes, path)?;
        let resolver = OneAsset {
            name,
            bytes: Arc::from(bytes),
        };
        let stage = Stage::builder()
            .resolver(resolver)
            .open(name)
            .map_err(|e| usd_error(path, "/", format!("not a readable USD layer: {}", chain(&e))))?;
        alone(&stage, path)?;
        let meters_per_unit = match stage
            .stage_metadata("metersPerUnit")
            .map_err(|e| meta_err(path, &e))?
        {
            None => 0.01,
            Some(v) => match as_f64(&v) {
                Some(m) if m.is_finite() && m > 0.0 => m,
                _ => {
                    return Err(usd_error(
                        path,
                        "/",
                        format!("metersPerUnit {v:?} is not a positive number"),
                    ));
                }
            },
        };
        let z_up = match stage.stage_metadata("upAxis").map_err(|e| meta_err(path, &e))? {
            None => false,
            Some(v) => match token(&v).as_deref() {
                Some("Y") => false,
                Some("Z") => true,
                _ => {
                    return Err(usd_error(
                        path,
                        "/",
                        format!("upAxis {v:?} is neither \"Y\" nor \"Z\""),
                    ));
                }
            },
        };
        Ok(Self {
            stage,
            path: path.to_path_buf(),
            meters_per_unit,
            z_up,
        })
    }

    /// An error at `prim` of this file.
    pub fn err(&self, prim: &str, reason: impl Into<String>) -> IoError {
        usd_error(&self.path, prim, reason)
    }

    /// An error at `prim` from a library error.
    pub fn lib_err(&self, prim: &str, what: &str, e: &anyhow::Error) -> IoError {
        self.err(prim, format!("{what}: {}", chain(e)))
    }

    /// Every prim path of the stage under `root` (all of it for `None`) in
    /// traversal order, with its type name. Active, loaded, defined prims
    /// only, as a renderer would see them.
    pub fn prims(&self, root: Option<&str>) -> Result<Vec<(String, String)>, IoError> {
        let mut paths = Vec::new();
        self.stage
            .traverse(openusd::usd::PrimPredicate::DEFAULT, |p| paths.push(p.clone()))
            .map_err(|e| self.lib_err("/", "cannot walk the stage", &e))?;
        alone(&self.stage, &self.path)?;
        if let Some(root) = root {
            let root = root.trim_end_matches('/');
            if !paths.iter().any(|p| p.as_str() == root) {
                return Err(self.err(root, "no such prim on the stage"));
            }
            let under = format!("{root}/");
            paths.retain(|p| p.as_str() == root || p.as_str().starts_with(&under));
        }
        paths
            .into_iter()
            .map(|p| {
                let ty = self
                    .stage
                    .prim(p.clone())
                    .type_name()
                    .map_err(|e| self.lib_err(p.as_str(), "cannot read the prim type", &e))?;
                Ok((
                    p.as_str().to_string(),
                    ty.map(|t| t.as_str().to_string()).unwrap_or_default(),
                ))
            })
            .collect()
    }

    /// The raw value of attribute `name` of `prim` at the default time, or
    /// else its earliest time sample (a cache has only samples).
    pub fn value(&self, prim: &str, name: &str) -> Result<Option<sdf::Value>, IoError> {
        let attr = self.stage.prim(prim).attribute(name);
        let read = |e: anyhow::Error| self.lib_err(prim, &format!("cannot read {name}"), &e);
        if let Some(v) = attr.get::<sdf::Value>().map_err(read)? {
            return Ok(Some(v));
        }
        Ok(attr
            .time_samples()
            .map_err(read)?
            .and_then(|s| s.into_iter().next().map(|(_, v)| v)))
    }

    /// Every time sample of attribute `name` of `prim`, or its default value
    /// as one sample at time 0 when it has none.
    pub fn samples(&self, prim: &str, name: &str) -> Result<Vec<(f64, sdf::Value)>, IoError> {
        let attr = self.stage.prim(prim).attribute(name);
        let read = |e: anyhow::Error| self.lib_err(prim, &format!("cannot read {name}"), &e);
        match attr.time_samples().map_err(read)? {
            Some(s) if !s.is_empty() => Ok(s),
            _ => Ok(attr
                .get::<sdf::Value>()
                .map_err(read)?
                .map(|v| vec![(0.0, v)])
                .unwrap_or_default()),
        }
    }

    /// A metadata field of attribute `name` of `prim` (for `interpolation`).
    pub fn attr_metadata(&self, prim: &str, name: &str, key: &str) -> Result<Option<sdf::Value>, IoError> {
        self.stage
            .prim(prim)
            .attribute(name)
            .get_metadata::<sdf::Value>(key)
            .map_err(|e| self.lib_err(prim, &format!("cannot read the {key} of {name}"), &e))
    }

    /// The local-to-world matrix of `prim` at `time` (row vectors, as USD
    /// writes them), composed up the namespace until an ancestor resets the
    /// stack.
    pub fn local_to_world(&self, prim: &str, time: Option<f64>) -> Result<gf::Matrix4d, IoError> {
        let mut m = gf::Matrix4d::IDENTITY;
        let mut path = sdf::Path::new(prim).map_err(|e| self.lib_err(prim, "bad prim path", &e))?;
        while !path.is_abs_root() {
            let here = path.as_str().to_string();
            let x = AnyXformable(self.stage.prim(path.clone()));
            let order = x
                .xform_op_order()
                .map_err(|e| self.lib_err(&here, "cannot read xformOpOrder", &e))?
                .unwrap_or_default();
            for op in &order {
                let base = op.strip_prefix("!invert!").unwrap_or(op);
                if base == "!resetXformStack!" {
                    continue;
                }
                let kind = base.strip_prefix("xformOp:").and_then(|k| k.split(':').next());
                if !kind.is_some_and(|k| k == "transform" || KNOWN_OPS.contains(&k)) {
                    return Err(self.err(
                        &here,
                        format!("xformOp {op:?} is not a transform this reader composes"),
                    ));
                }
            }
            let t = match time {
                Some(t) => openusd::usd::TimeCode::new(t),
                None => openusd::usd::TimeCode::EARLIEST,
            };
            let local = x
                .local_to_parent_transform(t)
                .map_err(|e| self.lib_err(&here, "cannot compose the transform", &e))?;
            // Row vectors: the local matrix applies first, its parent's after.
            m = m * local;
            if order.first().is_some_and(|o| o == "!resetXformStack!") {
                break;
            }
            path = path.parent().unwrap_or_else(sdf::Path::abs_root);
        }
        if m.0.iter().any(|v| !v.is_finite()) {
            return Err(self.err(prim, "the transform is not finite"));
        }
        Ok(m)
    }

    /// `p` (stage units and axes, in the prim's space under `m`) in metres,
    /// Y up: `(x, y, z) -> (x, z, -y)` for a Z-up stage.
    pub fn to_metres(&self, m: &gf::Matrix4d, p: [f64; 3]) -> Vec3 {
        let a = &m.0;
        let w = [
            p[0] * a[0] + p[1] * a[4] + p[2] * a[8] + a[12],
            p[0] * a[1] + p[1] * a[5] + p[2] * a[9] + a[13],
            p[0] * a[2] + p[1] * a[6] + p[2] * a[10] + a[14],
        ];
        let s = self.meters_per_unit;
        if self.z_up {
            Vec3::new((w[0] * s) as f32, (w[2] * s) as f32, (-w[1] * s) as f32)
        } else {
            Vec3::new((w[0] * s) as f32, (w[1] * s) as f32, (w[2] * s) as f32)
        }
    }
}

/// Parses the layer once on its own and checks every spec path, before the
/// stage sees it: the stage recurses without end (a stack overflow, which
/// aborts the process and cannot be caught) on a prim name the text parser
/// let through, such as `"Cub}c"`. The binary reader is lazy, so this costs
/// little there; text is parsed twice. A text syntax error is reported at
/// its line.
fn check_layer(bytes: &[u8], path: &Path) -> Result<(), IoError> {
    use openusd::sdf::AbstractData;
    let paths = if bytes.starts_with(b"PXR-USDC") {
        let data = openusd::usdc::CrateData::open(Cursor::new(bytes), true)
            .map_err(|e| usd_error(path, "/", format!("not a readable USD crate file: {}", chain(&e))))?;
        data.spec_paths()
    } else {
        let text = std::str::from_utf8(bytes).map_err(|e| {
            IoError::new(
                path,
                Location::Byte(e.valid_up_to() as u64),
                ErrorKind::Syntax("a USD text layer must be UTF-8".into()),
            )
        })?;
        let mut parser = openusd::usda::parser::Parser::new(text);
        let specs = parser.parse().map_err(|e| {
            let at = parser
                .last_error_highlight()
                .map_or(Location::File, |h| Location::Line(h.line));
            IoError::new(path, at, ErrorKind::Syntax(format!("USD text: {}", chain(&e))))
        })?;
        specs.into_keys().collect()
    };
    match paths.iter().find(|p| !valid_path(p.as_str())) {
        Some(bad) => Err(usd_error(
            path,
            bad.as_str(),
            "the path holds a name USD does not allow (letters, digits and _ only)",
        )),
        None => Ok(()),
    }
}

fn identifier(s: &str) -> bool {
    let mut c = s.chars();
    c.next().is_some_and(|f| f.is_alphabetic() || f == '_') && c.all(|x| x.is_alphanumeric() || x == '_')
}

/// Whether a spec path is absolute and made of identifiers: prim names
/// (with optional `{set=selection}` variant selections) and a property name
/// of identifiers joined by `:`.
fn valid_path(p: &str) -> bool {
    if p == "/" {
        return true;
    }
    let Some(rest) = p.strip_prefix('/') else {
        return false;
    };
    let (prims, prop) = match rest.split_once('.') {
        Some((a, b)) => (a, Some(b)),
        None => (rest, None),
    };
    // A prim element is an identifier, optionally with variant selections
    // (`Model{shading=red}Geom`): identifier characters, `=`, and braces
    // that open and close without nesting.
    let prim_ok = prims.split('/').all(|e| {
        let mut open = false;
        e.chars().next().is_some_and(|f| f.is_alphabetic() || f == '_')
            && e.chars().all(|c| match c {
                '{' if !open => {
                    open = true;
                    true
                }
                '}' if open => {
                    open = false;
                    true
                }
                '=' => open,
                c => c.is_alphanumeric() || c == '_',
            })
            && !open
    });
    prim_ok && prop.is_none_or(|q| q.split(':').all(identifier))
}

/// Refuses a stage that reached for another file: composition errors
/// accrue as prims are composed, so this runs after opening and after
/// walking the stage.
fn alone(stage: &Stage, path: &Path) -> Result<(), IoError> {
    match stage.composition_errors().first() {
        Some(e) => Err(usd_error(
            path,
            "/",
            format!(
                "the stage does not compose from this file alone ({e}); only the file given is read: \
                 flatten it first (usdcat --flatten)"
            ),
        )),
        None => Ok(()),
    }
}

fn meta_err(path: &Path, e: &anyhow::Error) -> IoError {
    usd_error(path, "/", format!("cannot read the stage metadata: {}", chain(e)))
}

/// An error and its causes on one line.
pub(crate) fn chain(e: &anyhow::Error) -> String {
    e.chain().map(|c| c.to_string()).collect::<Vec<_>>().join(": ")
}

pub(crate) fn as_f64(v: &sdf::Value) -> Option<f64> {
    match v {
        sdf::Value::Double(d) => Some(*d),
        sdf::Value::Float(f) => Some(*f as f64),
        sdf::Value::Int(i) => Some(*i as f64),
        sdf::Value::Int64(i) => Some(*i as f64),
        sdf::Value::Half(h) => Some(h.to_f32() as f64),
        _ => None,
    }
}

pub(crate) fn token(v: &sdf::Value) -> Option<String> {
    match v {
        sdf::Value::Token(t) => Some(t.as_str().to_string()),
        sdf::Value::String(s) => Some(s.clone()),
        _ => None,
    }
}

/// Integers of an `int[]` value.
pub(crate) fn ints(v: &sdf::Value) -> Option<Vec<i64>> {
    match v {
        sdf::Value::IntVec(a) => Some(a.iter().map(|&i| i as i64).collect()),
        sdf::Value::Int64Vec(a) => Some(a.clone()),
        sdf::Value::UintVec(a) => Some(a.iter().map(|&i| i as i64).collect()),
        _ => None,
    }
}

/// Floats of a `float[]`/`double[]`/`half[]` value.
pub(crate) fn floats(v: &sdf::Value) -> Option<Vec<f64>> {
    match v {
        sdf::Value::FloatVec(a) => Some(a.iter().map(|&f| f as f64).collect()),
        sdf::Value::DoubleVec(a) => Some(a.clone()),
        sdf::Value::HalfVec(a) => Some(a.iter().map(|h| h.to_f32() as f64).collect()),
        _ => None,
    }
}

/// Points of a `point3f[]`/`double3[]`/`half3[]` value.
pub(crate) fn points(v: &sdf::Value) -> Option<Vec<[f64; 3]>> {
    match v {
        sdf::Value::Vec3fVec(a) => Some(a.iter().map(|p| [p.x as f64, p.y as f64, p.z as f64]).collect()),
        sdf::Value::Vec3dVec(a) => Some(a.iter().map(|p| <[f64; 3]>::from(*p)).collect()),
        sdf::Value::Vec3hVec(a) => Some(
            a.iter()
                .map(|p| [p.x.to_f32() as f64, p.y.to_f32() as f64, p.z.to_f32() as f64])
                .collect(),
        ),
        _ => None,
    }
}
