//! Which Burn device runs the network, chosen by name on the command line.

use burn::tensor::Device;
use std::fmt;
use std::str::FromStr;

/// A backend the build may offer. The CPU one is always there; the GPU ones
/// exist when the crate is built with their feature (`wgpu`, `vulkan`, `cuda`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backend {
    /// Burn's pure-Rust `flex` backend, on every core.
    #[default]
    Cpu,
    /// wgpu on whatever graphics API the machine has (Vulkan, Metal, DX12).
    Wgpu,
    /// wgpu pinned to Vulkan.
    Vulkan,
    /// NVIDIA CUDA.
    Cuda,
}

impl Backend {
    pub const ALL: [Backend; 4] = [Backend::Cpu, Backend::Wgpu, Backend::Vulkan, Backend::Cuda];

    /// Whether this build can run it.
    pub fn compiled(self) -> bool {
        match self {
            Backend::Cpu => true,
            Backend::Wgpu => cfg!(feature = "wgpu"),
            Backend::Vulkan => cfg!(feature = "vulkan"),
            Backend::Cuda => cfg!(feature = "cuda"),
        }
    }

    /// The device, or why this build has none of this kind.
    pub fn device(self) -> Result<Device, String> {
        if !self.compiled() {
            let built: Vec<String> = Self::ALL.iter().filter(|b| b.compiled()).map(|b| b.to_string()).collect();
            return Err(format!(
                "this build has no {self} backend (rebuild with `--features {self}`); it has: {}",
                built.join(", ")
            ));
        }
        Ok(match self {
            Backend::Cpu => Device::flex(),
            #[cfg(feature = "wgpu")]
            Backend::Wgpu => Device::wgpu(Default::default()),
            #[cfg(feature = "vulkan")]
            Backend::Vulkan => Device::vulkan(Default::default()),
            #[cfg(feature = "cuda")]
            Backend::Cuda => Device::cuda(0),
            #[allow(unreachable_patterns)]
            _ => unreachable!("checked by compiled()"),
        })
    }
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Backend::Cpu => "cpu",
            Backend::Wgpu => "wgpu",
            Backend::Vulkan => "vulkan",
            Backend::Cuda => "cuda",
        })
    }
}

impl FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|b| b.to_string().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown backend {s:?}: cpu, wgpu, vulkan or cuda"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_and_cpu_is_always_there() {
        for b in Backend::ALL {
            assert_eq!(b.to_string().parse::<Backend>().unwrap(), b);
        }
        assert!(Backend::Cpu.device().is_ok());
        assert!("tpu".parse::<Backend>().unwrap_err().contains("unknown backend"));
    }
}
