//! From keyhairs to a picture: volumetric normals at rest carried to the
//! pose by parallel transport (paper section 4.1), render hairs interpolated
//! from keyhairs, then the hair-shade renderer. What `hair render` and `hair demo`
//! draw.

use hair_core::{Groom, TriangleMesh, Vec3};
use nalgebra::Rotation3;

use crate::{
    Image, InterpolationParams, RenderInput, RenderOptions, Rendered, ShadeError, ShadingModel, ShellParams,
    TransportedNormals, interpolate_render_hairs, render, render_shell, shell_normals,
};

/// A pose to draw.
pub struct Pose<'a> {
    /// The keyhairs at this pose.
    pub keyhairs: &'a Groom,
    /// The same keyhairs at rest, where the volumetric normals are computed;
    /// `None` when `keyhairs` is the rest pose.
    pub rest: Option<&'a Groom>,
    /// Rotation of the head since the rest pose (the root frames turn with it).
    pub head_rotation: Rotation3<f32>,
    /// The head or body, already posed.
    pub head: Option<&'a TriangleMesh>,
}

/// How to draw it.
pub struct PictureOptions {
    /// Renderer settings (size, shading model, shadows, lights...).
    pub render: RenderOptions,
    /// Render hairs per keyhair (1 draws the keyhairs themselves).
    pub render_hairs: usize,
    /// How the hair shell for volumetric normals is built.
    pub shell: ShellParams,
}

/// Volumetric normals of the rest pose re-posed on `pose.keyhairs`, or
/// `None` when the shading model does not use them.
pub fn posed_normals(
    pose: &Pose<'_>,
    shading: ShadingModel,
    shell: &ShellParams,
) -> Result<Option<Vec<Vec3>>, ShadeError> {
    if shading.volumetric_weight() == 0.0 {
        return Ok(None);
    }
    let rest = pose.rest.unwrap_or(pose.keyhairs);
    let rest_normals = shell_normals(rest, shell)?.normals;
    if pose.rest.is_none() {
        return Ok(Some(rest_normals));
    }
    let transported = TransportedNormals::at_rest(rest, &rest_normals)?;
    Ok(Some(
        transported.pose_with_head_rotation(pose.keyhairs, &pose.head_rotation)?,
    ))
}

/// Renders one pose.
pub fn render_pose(pose: &Pose<'_>, options: &PictureOptions) -> Result<Rendered, ShadeError> {
    let normals = posed_normals(pose, options.render.shading, &options.shell)?;
    let hairs;
    let (hair, normals) = if options.render_hairs > 1 {
        let params = InterpolationParams {
            per_keyhair: options.render_hairs,
            ..InterpolationParams::default()
        };
        hairs = interpolate_render_hairs(pose.keyhairs, normals.as_deref(), &params)?;
        (&hairs.groom, hairs.normals.as_deref())
    } else {
        (pose.keyhairs, normals.as_deref())
    };
    let input = RenderInput {
        hair,
        normals,
        head: pose.head,
        grid_shadow: None,
    };
    render(&input, &options.render)
}

/// Paper figure 3 as one image: the hair shell (the density isosurface,
/// shaded with its own normal), the hair with volumetric normals, and the
/// hair with Kajiya-Kay, side by side. All three share one camera.
pub fn figure3(pose: &Pose<'_>, options: &PictureOptions) -> Result<Image, ShadeError> {
    let rest = pose.rest.unwrap_or(pose.keyhairs);
    let shell = shell_normals(rest, &options.shell)?;
    let mut kajiya = PictureOptions {
        render: RenderOptions {
            shading: ShadingModel::KajiyaKay,
            ..options.render.clone()
        },
        render_hairs: options.render_hairs,
        shell: options.shell,
    };
    let kk = render_pose(pose, &kajiya)?;
    // One camera for all three panels: the framing chosen for the hair.
    kajiya.render.camera = Some(kk.camera);
    let mut volumetric = RenderOptions {
        shading: ShadingModel::Volumetric,
        ..kajiya.render.clone()
    };
    volumetric.camera = Some(kk.camera);
    let vol = render_pose(
        pose,
        &PictureOptions {
            render: volumetric,
            render_hairs: options.render_hairs,
            shell: options.shell,
        },
    )?;
    let input = RenderInput {
        hair: pose.keyhairs,
        normals: None,
        head: pose.head,
        grid_shadow: None,
    };
    let shell_img = render_shell(&shell.sdf, &input, &kajiya.render)?;
    Ok(Image::side_by_side(
        &[shell_img.image, vol.image, kk.image],
        [0.0, 0.0, 0.0],
    ))
}
