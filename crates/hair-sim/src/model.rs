//! The strand model: topology, rest pose (head-local), per-vertex masses,
//! kinematic flags and spring rest lengths.
//!
//! Each strand of `n` vertices carries springs `(i, i + o)` for `o = 1, 2, 3`
//! (edge, bending, torsion; Selle, Lentine and Fedkiw 2008), whose rest
//! lengths are the distances in the rest pose, so a curled rest shape is held.

use hair_core::Groom;

use crate::{SimError, transform::V3};

/// Largest spring reach along a strand: torsion springs join `i` and `i + 3`.
pub const MAX_SPRING_REACH: usize = 3;

/// How masses and kinematic vertices are derived from a groom.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrandParams {
    /// Hair density, kg/m³ (keratin: about 1300).
    pub density_kg_m3: f64,
    /// Strand thickness (diameter) when the groom has none, metres.
    pub default_thickness_m: f64,
    /// When set, every vertex gets this mass (kg) instead of density x volume.
    pub vertex_mass_kg: Option<f64>,
    /// The first this many vertices of each strand are kinematic (attached to
    /// the head), in addition to the groom's own pinned flags. 2 = root and
    /// first segment.
    pub kinematic_vertices: usize,
    /// Strands shorter than this (metres) are kinematic as a whole: stubble
    /// and degenerate strands (real grooms hold strands of 32 vertices within
    /// a tenth of a millimetre) ride with the head instead of being stepped,
    /// where contact pushes of a fraction of a millimetre would be strains
    /// of thousands of percent.
    pub min_dynamic_length_m: f64,
}

impl Default for StrandParams {
    fn default() -> Self {
        Self {
            density_kg_m3: 1300.0,
            default_thickness_m: 1e-4,
            vertex_mass_kg: None,
            kinematic_vertices: 2,
            min_dynamic_length_m: 1e-3,
        }
    }
}

/// Topology and rest state of every strand, in `f64`.
#[derive(Debug, Clone)]
pub struct StrandModel {
    /// `strand_count + 1` vertex offsets.
    pub offsets: Vec<usize>,
    /// Rest positions in head-local coordinates (the groom as given).
    pub rest: Vec<V3>,
    /// Mass of each vertex, kg.
    pub mass: Vec<f64>,
    /// Kinematic (pinned) flag of each vertex.
    pub pinned: Vec<bool>,
    /// `rest_length[i][o - 1]`: rest length of the spring `(i, i + o)`, or 0
    /// when `i + o` is past the strand's tip.
    pub rest_length: Vec<[f64; MAX_SPRING_REACH]>,
    /// `1 / rest_length` (0 where there is no spring).
    pub inv_rest_length: Vec<[f64; MAX_SPRING_REACH]>,
    /// Arc length of each strand at rest.
    pub strand_length: Vec<f64>,
}

impl StrandModel {
    /// Builds the model from a groom, validating it first.
    pub fn new(groom: &Groom, params: &StrandParams) -> Result<Self, SimError> {
        groom.validate(Groom::DEFAULT_MIN_SEGMENT)?;
        let offsets: Vec<usize> = groom.strand_offsets().iter().map(|&o| o as usize).collect();
        let rest: Vec<V3> = groom.positions().iter().map(|p| p.cast::<f64>()).collect();
        let n = rest.len();
        let mut mass = vec![0.0; n];
        let mut pinned = vec![false; n];
        let mut rest_length = vec![[0.0; MAX_SPRING_REACH]; n];
        let mut strand_length = Vec::with_capacity(groom.strand_count());
        for s in 0..groom.strand_count() {
            let (a, b) = (offsets[s], offsets[s + 1]);
            let thickness = groom
                .thickness()
                .map_or(params.default_thickness_m, |t| f64::from(t[s]));
            let linear_density = params.density_kg_m3 * std::f64::consts::PI * 0.25 * thickness * thickness;
            let mut length = 0.0;
            for i in a..b {
                for o in 1..=MAX_SPRING_REACH {
                    if i + o < b {
                        rest_length[i][o - 1] = (rest[i + o] - rest[i]).norm();
                    }
                }
                let seg_before = if i > a { rest_length[i - 1][0] } else { 0.0 };
                let seg_after = rest_length[i][0];
                length += seg_after;
                mass[i] = params
                    .vertex_mass_kg
                    .unwrap_or(0.5 * linear_density * (seg_before + seg_after));
                pinned[i] = groom.pinned()[i] || i - a < params.kinematic_vertices;
            }
            if length < params.min_dynamic_length_m {
                pinned[a..b].fill(true);
            }
            strand_length.push(length);
        }
        let inv_rest_length = rest_length
            .iter()
            .map(|r| r.map(|l| if l > 0.0 { 1.0 / l } else { 0.0 }))
            .collect();
        Ok(Self {
            offsets,
            rest,
            mass,
            pinned,
            rest_length,
            inv_rest_length,
            strand_length,
        })
    }

    /// Number of strands.
    pub fn strand_count(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.rest.len()
    }

    /// Vertex range of strand `s`.
    pub fn range(&self, s: usize) -> std::ops::Range<usize> {
        self.offsets[s]..self.offsets[s + 1]
    }

    /// Largest vertex count of any strand.
    pub fn max_strand_len(&self) -> usize {
        self.offsets.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0)
    }
}
