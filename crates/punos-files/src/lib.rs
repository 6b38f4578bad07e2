//! punos's file layer, below both the app and the local server (`punos-serve`): the one
//! shader file watcher ([`FileWatch`]), the one atomic save with a `.bak` ([`save_atomic`])
//! the size limit of a shader ([`MAX_SOURCE_BYTES`]), where the renderer's library lies on
//! disk ([`library_beside`]) and the error of a file operation ([`FileError`]). A crate of its own so the server
//! builds without the renderer and its GPU stack. Only the size limit exists on the web,
//! which has no file system.

mod error;
mod library;
#[cfg(not(target_arch = "wasm32"))]
mod save;
#[cfg(not(target_arch = "wasm32"))]
mod watch;

pub use error::FileError;
pub use library::{library_beside, LIBRARY_FILES};
#[cfg(not(target_arch = "wasm32"))]
pub use save::save_atomic;
#[cfg(not(target_arch = "wasm32"))]
pub use watch::{FileEvent, FileWatch, WatchError};

/// The largest shader text punos compiles (and reads, and accepts from the page): about 20
/// times the shipped one. Beyond it a file is more likely a mistake than a shader, and naga would
/// keep the UI busy for seconds.
pub const MAX_SOURCE_BYTES: usize = 1024 * 1024;
