//! A live view in [tev](https://github.com/Tom94/tev): every quantity of a run is sent to a
//! running tev as an image as soon as it is computed (feature `tev`).
//!
//! [`Tev`] is a [`Viewer`]: attach it to the run's [`crate::Progress`]
//! ([`crate::Progress::with_viewer`]) and the pipeline functions hand it their images. It
//! speaks tev's IPC protocol over TCP through the `tev_client` crate: per image, once, a
//! *create image* packet (the name, the size, the channels `R`, `G`, `B`; it selects the
//! new image), then *update image* packets with the pixels (32-bit floats, interleaved,
//! in bands of at most [`BAND_PIXELS`] pixels so that no packet is huge). An image sent
//! again under the same name and size is updated in place.
//!
//! The view never changes a run: it only reads the pixels. When the connection fails
//! (tev was closed), the view goes quiet and keeps the error ([`Tev::failure`]); the
//! caller decides how to say so.

use std::collections::HashMap;
use std::io;
use std::net::{TcpStream, ToSocketAddrs};
use std::sync::Mutex;
use std::time::Duration;

use glam::Vec3;
use tev_client::{PacketCreateImage, PacketUpdateImage, TevClient};

use crate::progress::Viewer;

/// tev's default address, `127.0.0.1:14158` (tev's `--hostname` default).
pub const DEFAULT_ADDRESS: &str = "127.0.0.1:14158";

/// How long [`Tev::connect`] waits for each address to accept: 1 s.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(1);

/// How long one write may block before the view gives up on tev: 30 s.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(30);

/// The most pixels one *update image* packet carries: 2^20 (12 MiB of RGB floats).
pub const BAND_PIXELS: usize = 1 << 20;

/// The channels of every image sent.
const CHANNELS: [&str; 3] = ["R", "G", "B"];

/// A connection to a running tev.
pub struct Tev {
    address: String,
    state: Mutex<State>,
}

struct State {
    /// `None` once a write failed.
    client: Option<TevClient>,
    /// The size of each image created so far.
    created: HashMap<String, (u32, u32)>,
    /// The first write error.
    failure: Option<String>,
}

impl Tev {
    /// Connects to the tev listening at `address` (`HOST:PORT`, e.g.
    /// [`DEFAULT_ADDRESS`]), waiting at most [`CONNECT_TIMEOUT`] per resolved address.
    /// Errors: the address does not resolve, or nothing accepts there.
    pub fn connect(address: &str) -> io::Result<Tev> {
        let mut last = io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("`{address}` resolves to no address (expected HOST:PORT)"),
        );
        for addr in address.to_socket_addrs()? {
            match TcpStream::connect_timeout(&addr, CONNECT_TIMEOUT) {
                Ok(stream) => {
                    stream.set_write_timeout(Some(WRITE_TIMEOUT))?;
                    // Packets are written whole; no need to wait for more data.
                    stream.set_nodelay(true)?;
                    return Ok(Tev {
                        address: address.to_string(),
                        state: Mutex::new(State {
                            client: Some(TevClient::wrap(stream)),
                            created: HashMap::new(),
                            failure: None,
                        }),
                    });
                }
                Err(e) => last = e,
            }
        }
        Err(last)
    }

    /// The address connected to, as given to [`Tev::connect`].
    pub fn address(&self) -> &str {
        &self.address
    }

    /// The error that stopped the view, if a write failed (nothing was sent after it).
    pub fn failure(&self) -> Option<String> {
        self.lock().failure.clone()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Viewer for Tev {
    fn show(&self, name: &str, width: u32, height: u32, pixels: &[Vec3]) {
        let n = width as usize * height as usize;
        if n == 0 || pixels.len() != n {
            return;
        }
        // tev's strings end at a NUL; ours never hold one, but never panic on it.
        let name = name.replace('\0', " ");
        let mut state = self.lock();
        let State {
            client,
            created,
            failure,
        } = &mut *state;
        let Some(c) = client.as_mut() else {
            return;
        };
        match send(c, created, &name, width, height, pixels) {
            Ok(()) => {}
            Err(e) => {
                *failure = Some(format!("tev at {}: {e}", self.address));
                *client = None;
            }
        }
    }
}

/// Creates the image `name` if it is new or changed size, then sends its pixels in bands
/// of whole rows.
fn send(
    client: &mut TevClient,
    created: &mut HashMap<String, (u32, u32)>,
    name: &str,
    width: u32,
    height: u32,
    pixels: &[Vec3],
) -> io::Result<()> {
    if created.get(name) != Some(&(width, height)) {
        client.send(PacketCreateImage {
            image_name: name,
            grab_focus: true,
            width,
            height,
            channel_names: &CHANNELS,
        })?;
        created.insert(name.to_string(), (width, height));
    }
    let rows_per_band = (BAND_PIXELS / width as usize).clamp(1, height as usize);
    let w = width as usize;
    for (band, rows) in pixels.chunks(rows_per_band * w).enumerate() {
        let data: Vec<f32> = rows.iter().flat_map(|p| p.to_array()).collect();
        client.send(PacketUpdateImage {
            image_name: name,
            grab_focus: false,
            channel_names: &CHANNELS,
            channel_offsets: &[0, 1, 2],
            channel_strides: &[3, 3, 3],
            x: 0,
            y: (band * rows_per_band) as u32,
            width,
            height: (rows.len() / w) as u32,
            data: &data,
        })?;
    }
    Ok(())
}
