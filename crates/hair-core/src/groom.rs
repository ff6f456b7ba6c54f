//! A groom as structure-of-arrays: every vertex of every strand in one flat
//! array, strands delimited by offsets. A view of one strand is a pair of
//! slices, as cheap as a view of all of them.

use std::ops::Range;

use crate::{Aabb, GroomError, Vec3};

/// Segments shorter than this (in the groom's length unit) are rejected by
/// [`Groom::validate`] with [`Groom::DEFAULT_MIN_SEGMENT`].
const DEFAULT_MIN_SEGMENT: f32 = 1e-7;

/// Strands stored as flat arrays.
///
/// Invariants (checked by [`Groom::new`]): `strand_offsets` starts at 0, never
/// decreases and ends at the vertex count; `pinned` has one flag per vertex;
/// `thickness`, when present, one value per strand. Geometric checks (finite
/// coordinates, two vertices per strand, no coincident vertices) are
/// [`Groom::validate`]'s job, so that a reader can report them with context.
#[derive(Debug, Clone, PartialEq)]
pub struct Groom {
    positions: Vec<Vec3>,
    strand_offsets: Vec<u32>,
    pinned: Vec<bool>,
    thickness: Option<Vec<f32>>,
}

/// A borrowed view of one strand.
#[derive(Debug, Clone, Copy)]
pub struct StrandRef<'a> {
    /// Index of the strand in its groom.
    pub index: usize,
    /// Vertex positions, root first.
    pub positions: &'a [Vec3],
    /// Per-vertex pinned (kinematic) flags.
    pub pinned: &'a [bool],
    /// Strand thickness, when the groom has one.
    pub thickness: Option<f32>,
}

impl StrandRef<'_> {
    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the strand has no vertex.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Segment lengths, root to tip.
    pub fn segment_lengths(&self) -> impl Iterator<Item = f32> + '_ {
        self.positions.windows(2).map(|w| (w[1] - w[0]).norm())
    }

    /// Arc length of the polyline.
    pub fn length(&self) -> f32 {
        self.segment_lengths().sum()
    }
}

/// Minimum, median and maximum of a set of segment lengths.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentStats {
    /// Shortest segment.
    pub min: f32,
    /// Median segment (lower median for an even count).
    pub median: f32,
    /// Longest segment.
    pub max: f32,
}

impl Groom {
    /// The default tolerance for [`Groom::validate`].
    pub const DEFAULT_MIN_SEGMENT: f32 = DEFAULT_MIN_SEGMENT;

    /// Builds a groom from its arrays, checking that they fit together.
    pub fn new(
        positions: Vec<Vec3>,
        strand_offsets: Vec<u32>,
        pinned: Vec<bool>,
        thickness: Option<Vec<f32>>,
    ) -> Result<Self, GroomError> {
        let bad = |reason: String| Err(GroomError::BadOffsets { reason });
        if positions.len() > u32::MAX as usize {
            return bad(format!("{} vertices exceed the u32 index range", positions.len()));
        }
        match (strand_offsets.first(), strand_offsets.last()) {
            (Some(0), Some(&last)) if last as usize == positions.len() => {}
            (None, _) => return bad("no offsets (need strands + 1 entries)".into()),
            (Some(&first), Some(&last)) => {
                return bad(format!(
                    "offsets run {first}..{last} but there are {} vertices",
                    positions.len()
                ));
            }
            _ => unreachable!("first and last exist together"),
        }
        if let Some(i) = strand_offsets.windows(2).position(|w| w[1] < w[0]) {
            return bad(format!(
                "offset {} decreases ({} -> {})",
                i + 1,
                strand_offsets[i],
                strand_offsets[i + 1]
            ));
        }
        if pinned.len() != positions.len() {
            return Err(GroomError::LengthMismatch {
                array: "pinned",
                got: pinned.len(),
                expected: positions.len(),
            });
        }
        let strands = strand_offsets.len() - 1;
        if let Some(t) = &thickness
            && t.len() != strands
        {
            return Err(GroomError::LengthMismatch {
                array: "thickness",
                got: t.len(),
                expected: strands,
            });
        }
        Ok(Self {
            positions,
            strand_offsets,
            pinned,
            thickness,
        })
    }

    /// Builds a groom from one vertex list per strand, with each root (first
    /// vertex) pinned and no thickness.
    pub fn from_strands<S: AsRef<[Vec3]>>(strands: impl IntoIterator<Item = S>) -> Result<Self, GroomError> {
        let mut positions = Vec::new();
        let mut offsets = vec![0u32];
        let mut pinned = Vec::new();
        for s in strands {
            let s = s.as_ref();
            positions.extend_from_slice(s);
            pinned.extend((0..s.len()).map(|i| i == 0));
            offsets.push(
                u32::try_from(positions.len()).map_err(|_| GroomError::BadOffsets {
                    reason: "more than u32::MAX vertices".into(),
                })?,
            );
        }
        Self::new(positions, offsets, pinned, None)
    }

    /// Checks the geometry: every coordinate finite, every strand at least two
    /// vertices, every segment at least `min_segment` long, every thickness
    /// finite and positive. The error names the first strand and vertex at fault.
    pub fn validate(&self, min_segment: f32) -> Result<(), GroomError> {
        for s in self.strands() {
            if s.len() < 2 {
                return Err(GroomError::TooFewVertices {
                    strand: s.index,
                    count: s.len(),
                });
            }
            if let Some((vertex, p)) = s
                .positions
                .iter()
                .enumerate()
                .find(|(_, p)| !p.iter().all(|c| c.is_finite()))
            {
                return Err(GroomError::NonFinite {
                    strand: s.index,
                    vertex,
                    value: [p.x, p.y, p.z],
                });
            }
            if let Some((vertex, length)) = s
                .segment_lengths()
                .enumerate()
                .find(|&(_, l)| l.is_nan() || l < min_segment)
            {
                return Err(GroomError::ShortSegment {
                    strand: s.index,
                    vertex,
                    length,
                    tolerance: min_segment,
                });
            }
            if let Some(t) = s.thickness
                && !(t.is_finite() && t > 0.0)
            {
                return Err(GroomError::BadThickness {
                    strand: s.index,
                    value: t,
                });
            }
        }
        Ok(())
    }

    /// Number of strands.
    pub fn strand_count(&self) -> usize {
        self.strand_offsets.len() - 1
    }

    /// Number of vertices over all strands.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Whether the groom has no strand.
    pub fn is_empty(&self) -> bool {
        self.strand_count() == 0
    }

    /// The vertex index range of strand `i`. Panics if `i` is out of range.
    pub fn strand_range(&self, i: usize) -> Range<usize> {
        self.strand_offsets[i] as usize..self.strand_offsets[i + 1] as usize
    }

    /// A view of strand `i`. Panics if `i` is out of range.
    pub fn strand(&self, i: usize) -> StrandRef<'_> {
        let r = self.strand_range(i);
        StrandRef {
            index: i,
            positions: &self.positions[r.clone()],
            pinned: &self.pinned[r],
            thickness: self.thickness.as_ref().map(|t| t[i]),
        }
    }

    /// Views of every strand, in order.
    pub fn strands(&self) -> impl ExactSizeIterator<Item = StrandRef<'_>> + '_ {
        (0..self.strand_count()).map(|i| self.strand(i))
    }

    /// All vertex positions, strand after strand.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Mutable positions (the topology cannot change through this).
    pub fn positions_mut(&mut self) -> &mut [Vec3] {
        &mut self.positions
    }

    /// `strand_count() + 1` offsets into the vertex arrays.
    pub fn strand_offsets(&self) -> &[u32] {
        &self.strand_offsets
    }

    /// Per-vertex pinned flags.
    pub fn pinned(&self) -> &[bool] {
        &self.pinned
    }

    /// Mutable pinned flags.
    pub fn pinned_mut(&mut self) -> &mut [bool] {
        &mut self.pinned
    }

    /// Number of pinned vertices.
    pub fn pinned_count(&self) -> usize {
        self.pinned.iter().filter(|&&p| p).count()
    }

    /// Per-strand thickness, when the source had one.
    pub fn thickness(&self) -> Option<&[f32]> {
        self.thickness.as_deref()
    }

    /// The same strands with new positions (for example one simulated frame).
    pub fn with_positions(&self, positions: Vec<Vec3>) -> Result<Self, GroomError> {
        if positions.len() != self.positions.len() {
            return Err(GroomError::LengthMismatch {
                array: "positions",
                got: positions.len(),
                expected: self.positions.len(),
            });
        }
        Ok(Self {
            positions,
            ..self.clone()
        })
    }

    /// The chosen strands (in the order given; repeats allowed), with their
    /// pinned flags and thickness. Panics if an index is out of range.
    pub fn select_strands(&self, strands: impl IntoIterator<Item = usize>) -> Groom {
        let mut positions = Vec::new();
        let mut pinned = Vec::new();
        let mut offsets = vec![0u32];
        let mut thickness = self.thickness.as_ref().map(|_| Vec::new());
        for s in strands {
            let r = self.strand_range(s);
            positions.extend_from_slice(&self.positions[r.clone()]);
            pinned.extend_from_slice(&self.pinned[r]);
            // A subset of a groom has fewer vertices than u32::MAX.
            offsets.push(positions.len() as u32);
            if let (Some(out), Some(t)) = (thickness.as_mut(), &self.thickness) {
                out.push(t[s]);
            }
        }
        Groom {
            positions,
            strand_offsets: offsets,
            pinned,
            thickness,
        }
    }

    /// Bounding box of all vertices.
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(&self.positions)
    }

    /// Minimum, median and maximum segment length over all strands, or `None`
    /// when the groom has no segment.
    pub fn segment_stats(&self) -> Option<SegmentStats> {
        let mut lengths: Vec<f32> = self
            .strands()
            .flat_map(|s| s.segment_lengths().collect::<Vec<_>>())
            .collect();
        if lengths.is_empty() {
            return None;
        }
        lengths.sort_by(f32::total_cmp);
        Some(SegmentStats {
            min: lengths[0],
            median: lengths[(lengths.len() - 1) / 2],
            max: lengths[lengths.len() - 1],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_strands() -> Groom {
        Groom::from_strands([
            vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(0.0, -1.0, 0.0),
                Vec3::new(0.0, -2.0, 0.0),
            ],
            vec![Vec3::new(1.0, 0.0, 0.0), Vec3::new(1.0, -0.5, 0.0)],
        ])
        .unwrap()
    }

    #[test]
    fn views_and_counts() {
        let g = two_strands();
        assert_eq!(g.strand_count(), 2);
        assert_eq!(g.vertex_count(), 5);
        assert_eq!(g.pinned_count(), 2);
        assert_eq!(g.strand(1).positions.len(), 2);
        assert!((g.strand(0).length() - 2.0).abs() < 1e-6);
        let st = g.segment_stats().unwrap();
        assert_eq!((st.min, st.median, st.max), (0.5, 1.0, 1.0));
        assert_eq!(g.bounds().max, Vec3::new(1.0, 0.0, 0.0));
        g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
    }

    #[test]
    fn selected_strands_keep_their_vertices_and_flags() {
        let g = two_strands();
        let sub = g.select_strands([1]);
        assert_eq!(sub.strand_count(), 1);
        assert_eq!(sub.strand(0).positions, g.strand(1).positions);
        assert_eq!(sub.strand(0).pinned, g.strand(1).pinned);
        let every_other = g.select_strands((0..g.strand_count()).step_by(2));
        assert_eq!(every_other.vertex_count(), 3);
    }

    #[test]
    fn inconsistent_offsets_are_rejected() {
        let p = vec![Vec3::zeros(); 3];
        assert!(matches!(
            Groom::new(p.clone(), vec![0, 2], vec![false; 3], None),
            Err(GroomError::BadOffsets { .. })
        ));
        assert!(matches!(
            Groom::new(p.clone(), vec![0, 2, 1, 3], vec![false; 3], None),
            Err(GroomError::BadOffsets { .. })
        ));
        assert!(matches!(
            Groom::new(p, vec![0, 3], vec![false; 2], None),
            Err(GroomError::LengthMismatch { array: "pinned", .. })
        ));
    }

    #[test]
    fn non_finite_coordinate_is_rejected_naming_strand_and_vertex() {
        let mut g = two_strands();
        g.positions_mut()[4].y = f32::NAN;
        let e = g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap_err();
        assert!(
            matches!(
                e,
                GroomError::NonFinite {
                    strand: 1,
                    vertex: 1,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("strand 1, vertex 1"));
    }

    #[test]
    fn single_vertex_strand_is_rejected() {
        let g = Groom::from_strands([vec![Vec3::zeros()]]).unwrap();
        assert!(matches!(
            g.validate(Groom::DEFAULT_MIN_SEGMENT),
            Err(GroomError::TooFewVertices { strand: 0, count: 1 })
        ));
    }

    #[test]
    fn zero_length_segment_is_rejected() {
        let g = Groom::from_strands([vec![Vec3::zeros(), Vec3::x(), Vec3::x()]]).unwrap();
        let e = g.validate(1e-6).unwrap_err();
        assert!(
            matches!(
                e,
                GroomError::ShortSegment {
                    strand: 0,
                    vertex: 1,
                    ..
                }
            ),
            "{e}"
        );
    }
}
