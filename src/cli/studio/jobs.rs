//! The studio's jobs: at most [`MAX_RUNNING`] at once over every page, at
//! most one preview per page (a newer preview cancels the older through its
//! [`Progress`] and waits for it to stop), at most one export per page.
//!
//! Guarantees: a page's preview never runs beside another of the same
//! page; a request that waits more than [`WAIT`] for a free job, or arrives
//! while [`MAX_WAITING`] others wait, is refused (503) rather than queued
//! without end; the peaks of running jobs are recorded for `/api/jobs`.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use futurist::progress::Progress;
use tokio::sync::Semaphore;

/// Jobs that run at once over every page.
pub const MAX_RUNNING: usize = 2;

/// Requests that may wait for a job at once.
pub const MAX_WAITING: usize = 64;

/// Pages (client ids) remembered at once.
pub const MAX_CLIENTS: usize = 64;

/// How long a request waits for a free job.
pub const WAIT: Duration = Duration::from_secs(60);

/// What a job is for: a page has one of each at a time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A preview: a newer one cancels the older.
    Preview,
    /// An export: refused while the page's last one runs.
    Export,
    /// A sweep's contact grid: refused while the page's last one runs.
    Sweep,
}

/// Why a job did not run.
#[derive(Debug)]
pub enum Refused {
    /// A newer preview of the same page took its place (409).
    Superseded,
    /// Too many jobs or pages (503).
    Busy(&'static str),
    /// The job itself failed (its message).
    Failed(anyhow::Error),
}

/// A job of one page, as the progress stream shows it.
#[derive(Default)]
pub struct Slot {
    /// The job's number (every job of the server has its own).
    pub job: u64,
    /// Its progress while it runs.
    pub progress: Option<Arc<Progress>>,
    /// "queued", "running", "done", "error" or "cancelled".
    pub state: &'static str,
}

/// GLBs made by one job, with its number.
pub type Made = Option<(u64, Vec<Arc<Vec<u8>>>)>;

/// One page's jobs.
#[derive(Default)]
pub struct Client {
    /// Held by the page's running preview.
    preview_lock: tokio::sync::Mutex<()>,
    /// The page's latest preview.
    pub preview: Mutex<Slot>,
    /// The page's latest export.
    pub export: Mutex<Slot>,
    /// The page's latest sweep.
    pub sweep: Mutex<Slot>,
    /// The latest finished sweep's GLBs, with its job number.
    pub cells: Mutex<Made>,
    /// The latest finished preview's GLB, with its job number.
    pub glb: Mutex<Option<(u64, Arc<Vec<u8>>)>>,
    /// The page's previews running now.
    running: AtomicUsize,
}

/// Every page's jobs and the shared limit.
pub struct Jobs {
    permits: Arc<Semaphore>,
    clients: Mutex<HashMap<String, Arc<Client>>>,
    next: AtomicU64,
    waiting: AtomicUsize,
    running: AtomicUsize,
    /// Most jobs seen running at once.
    pub peak_running: AtomicUsize,
    /// Most previews of one page seen running at once.
    pub peak_per_client: AtomicUsize,
}

impl Default for Jobs {
    fn default() -> Self {
        Jobs {
            permits: Arc::new(Semaphore::new(MAX_RUNNING)),
            clients: Mutex::default(),
            next: AtomicU64::new(1),
            waiting: AtomicUsize::new(0),
            running: AtomicUsize::new(0),
            peak_running: AtomicUsize::new(0),
            peak_per_client: AtomicUsize::new(0),
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A page's id: 1 to 64 letters, digits or `-`.
pub fn valid_client(id: &str) -> bool {
    (1..=64).contains(&id.len()) && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
}

/// Counts a waiting request while it lives.
struct Waiting<'a>(&'a AtomicUsize);

impl Drop for Waiting<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

impl Jobs {
    /// The page `id`'s jobs, if it is known.
    pub fn find(&self, id: &str) -> Option<Arc<Client>> {
        lock(&self.clients).get(id).cloned()
    }

    /// The page `id`'s jobs, remembered from now on.
    fn client(&self, id: &str) -> Result<Arc<Client>, Refused> {
        let mut clients = lock(&self.clients);
        if let Some(c) = clients.get(id) {
            return Ok(c.clone());
        }
        if clients.len() >= MAX_CLIENTS {
            return Err(Refused::Busy("too many pages are open"));
        }
        let c = Arc::new(Client::default());
        clients.insert(id.to_string(), c.clone());
        Ok(c)
    }

    /// Jobs running now.
    pub fn running(&self) -> usize {
        self.running.load(Ordering::SeqCst)
    }

    /// Runs `work` as page `id`'s preview (cancelling the page's older one)
    /// or as its export or sweep (`kind`), on a blocking thread once a job is
    /// free. Returns the job's number and what `work` returned.
    pub async fn run<T: Send + 'static>(
        &self,
        id: &str,
        kind: Kind,
        work: impl FnOnce(&Progress) -> anyhow::Result<T> + Send + 'static,
    ) -> Result<(u64, T), Refused> {
        let client = self.client(id)?;
        if self.waiting.fetch_add(1, Ordering::SeqCst) >= MAX_WAITING {
            self.waiting.fetch_sub(1, Ordering::SeqCst);
            return Err(Refused::Busy("too many requests are waiting"));
        }
        let waiting = Waiting(&self.waiting);
        let job = self.next.fetch_add(1, Ordering::SeqCst);
        let progress = Arc::new(Progress::new());
        let export = kind != Kind::Preview;
        let slot = match kind {
            Kind::Preview => &client.preview,
            Kind::Export => &client.export,
            Kind::Sweep => &client.sweep,
        };
        {
            let mut s = lock(slot);
            if export && s.state == "running" {
                return Err(Refused::Busy(
                    "this page's last export or sweep is still running",
                ));
            }
            if let Some(old) = s.progress.replace(progress.clone()) {
                old.cancel();
            }
            *s = Slot {
                job,
                progress: Some(progress.clone()),
                state: "queued",
            };
        }
        let _own = if export {
            None
        } else {
            Some(client.preview_lock.lock().await)
        };
        let permit = tokio::time::timeout(WAIT, self.permits.clone().acquire_owned()).await;
        drop(waiting);
        let Ok(Ok(_permit)) = permit else {
            return Err(Refused::Busy("every job is taken; try again"));
        };
        if progress.cancelled() {
            return Err(Refused::Superseded);
        }
        self.set_state(slot, job, "running");
        let result = self.counted(&client, !export, progress, work).await;
        let state = match &result {
            Ok(_) => "done",
            Err(Refused::Superseded) => "cancelled",
            Err(_) => "error",
        };
        self.set_state(slot, job, state);
        result.map(|t| (job, t))
    }

    fn set_state(&self, slot: &Mutex<Slot>, job: u64, state: &'static str) {
        let mut s = lock(slot);
        if s.job == job {
            s.state = state;
        }
    }

    /// Runs `work` on a blocking thread, counting it and its page's.
    async fn counted<T: Send + 'static>(
        &self,
        client: &Client,
        preview: bool,
        progress: Arc<Progress>,
        work: impl FnOnce(&Progress) -> anyhow::Result<T> + Send + 'static,
    ) -> Result<T, Refused> {
        let all = self.running.fetch_add(1, Ordering::SeqCst) + 1;
        self.peak_running.fetch_max(all, Ordering::SeqCst);
        if preview {
            let own = client.running.fetch_add(1, Ordering::SeqCst) + 1;
            self.peak_per_client.fetch_max(own, Ordering::SeqCst);
        }
        let p = progress.clone();
        let joined = tokio::task::spawn_blocking(move || work(&p)).await;
        self.running.fetch_sub(1, Ordering::SeqCst);
        if preview {
            client.running.fetch_sub(1, Ordering::SeqCst);
        }
        match joined {
            Ok(Ok(t)) => Ok(t),
            Ok(Err(e))
                if progress.cancelled()
                    || matches!(e.downcast_ref(), Some(futurist::Error::Cancelled)) =>
            {
                Err(Refused::Superseded)
            }
            Ok(Err(e)) => Err(Refused::Failed(e)),
            Err(e) => Err(Refused::Failed(anyhow::anyhow!("the job stopped: {e}"))),
        }
    }
}
