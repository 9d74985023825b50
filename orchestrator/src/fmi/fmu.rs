//! An opened FMU: unpacked files, parsed model description, loaded binary. Instances made
//! from it share these through `Arc`s, so the `Fmu` itself may be dropped first.

use std::path::Path;
use std::sync::Arc;

use thiserror::Error;

use super::archive::{self, ArchiveError, ExtractedFmu};
use super::instance::{Instance, InstanceError};
use super::library::{Library, LibraryError};
use super::model_description::{self, ModelDescription, ModelDescriptionError};

#[derive(Debug, Error)]
pub enum FmuError {
    #[error(transparent)]
    Archive(#[from] ArchiveError),
    #[error(transparent)]
    ModelDescription(#[from] ModelDescriptionError),
    #[error(transparent)]
    Library(#[from] LibraryError),
    #[error(transparent)]
    Instance(#[from] InstanceError),
}

#[derive(Debug)]
pub struct Fmu {
    files: Arc<ExtractedFmu>,
    model: Arc<ModelDescription>,
    library: Arc<Library>,
}

impl Fmu {
    /// Unpack, parse and load the FMU at `path`.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, FmuError> {
        let files = archive::extract(path.as_ref())?;
        let model = read_model_description(files.root())?;
        let library = Library::load(files.root(), &model)?;
        Ok(Self {
            files: Arc::new(files),
            model: Arc::new(model),
            library: Arc::new(library),
        })
    }

    /// A Co-Simulation instance named `instance_name` (fmpy uses the model identifier).
    pub fn instantiate(&self, instance_name: &str) -> Result<Instance, InstanceError> {
        self.instance(instance_name, false)
    }

    /// As [`Fmu::instantiate`] with the FMU's debug logging switched on at instantiation.
    pub fn instantiate_with_logging(&self, instance_name: &str) -> Result<Instance, InstanceError> {
        self.instance(instance_name, true)
    }

    pub fn model_description(&self) -> &ModelDescription {
        &self.model
    }

    pub fn files(&self) -> &ExtractedFmu {
        &self.files
    }

    pub fn library(&self) -> &Library {
        &self.library
    }

    fn instance(&self, instance_name: &str, logging_on: bool) -> Result<Instance, InstanceError> {
        Instance::new(
            Arc::clone(&self.library),
            Arc::clone(&self.model),
            Arc::clone(&self.files),
            instance_name,
            logging_on,
        )
    }
}

/// Parse `modelDescription.xml` of an unpacked FMU.
pub fn read_model_description(root: &Path) -> Result<ModelDescription, ModelDescriptionError> {
    let text = archive::read_to_string(&root.join("modelDescription.xml"))
        .map_err(|e| ModelDescriptionError::Io(e.to_string()))?;
    model_description::parse(&text)
}

/// Read only the model description and file list of an FMU (for `hess info`), without loading
/// its binary.
pub fn inspect(path: impl AsRef<Path>) -> Result<(ModelDescription, Vec<String>), FmuError> {
    let files = archive::extract(path.as_ref())?;
    let model = read_model_description(files.root())?;
    let mut names = Vec::new();
    collect_files(files.root(), files.root(), &mut names);
    names.sort();
    Ok((model, names))
}

fn collect_files(root: &Path, dir: &Path, out: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect_files(root, &path, out);
        } else if let Ok(relative) = path.strip_prefix(root) {
            // Archive names: `/` between the parts on every OS (Windows' paths use `\`).
            let parts: Vec<_> = relative
                .components()
                .map(|c| c.as_os_str().to_string_lossy())
                .collect();
            out.push(parts.join("/"));
        }
    }
}
