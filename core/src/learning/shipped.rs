//! The networks shipped in `assets/models/` (manifest: `assets/models/manifest.json`),
//! embedded in the library so that the network planners work without any file next to
//! the program (the CLI, the workbench, the web page and the Python package alike).

use super::features::Policy;

/// `(file name, bytes)` of the shipped network for `policy` in scenario `kind`
/// (`none`, `wall`, `trees`), if there is one.
pub fn shipped(policy: Policy, kind: &str) -> Option<(&'static str, &'static [u8])> {
    const MODELS: &[(Policy, &str, &str, &[u8])] = &[
        (
            Policy::ViaPoint,
            "none",
            "via-point-none.safetensors",
            include_bytes!("../../../assets/models/via-point-none.safetensors"),
        ),
        (
            Policy::ViaPoint,
            "wall",
            "via-point-wall.safetensors",
            include_bytes!("../../../assets/models/via-point-wall.safetensors"),
        ),
        (
            Policy::ViaPoint,
            "trees",
            "via-point-trees.safetensors",
            include_bytes!("../../../assets/models/via-point-trees.safetensors"),
        ),
        (
            Policy::Control,
            "none",
            "control-none.safetensors",
            include_bytes!("../../../assets/models/control-none.safetensors"),
        ),
        (
            Policy::Control,
            "wall",
            "control-wall.safetensors",
            include_bytes!("../../../assets/models/control-wall.safetensors"),
        ),
    ];
    MODELS.iter().find(|(p, k, _, _)| *p == policy && *k == kind).map(|&(_, _, name, bytes)| (name, bytes))
}
