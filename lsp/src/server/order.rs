//! The order of messages, with documents opened side by side.
//!
//! The transport hands each message to the server in the order it came and
//! runs up to `MESSAGES_AT_ONCE` of them at once. A change, a close or a
//! request must see every document opened before it, so the server used to
//! parse each opened document before looking at the next message: opening
//! thousands of files was one parse after another on one thread. Now a
//! `didOpen` starts and the next message is looked at at once; opens run
//! side by side in the document lane (`work.rs`). Every other message
//! waits, in the order it came, until each open that came before it has
//! put its document in the world, and then starts as it did before
//! (its first step runs before the next waiting message may start). With
//! no open under way, nothing waits.
//!
//! [`Ordered`] wraps the service; [`Order`] is what it and the `didOpen`
//! handler share.

use std::collections::{BTreeSet, HashMap};
use std::future::Future;
use std::pin::Pin;
use std::sync::{Arc, Mutex, PoisonError};
use std::task::{Context, Poll};

use tokio::sync::Notify;
use tower_lsp_server::jsonrpc::{Request, Response};
use tower_lsp_server::ls_types::Uri;
use tower_service::Service;

/// The opens under way and the messages waiting for them.
#[derive(Debug, Default)]
pub struct Order {
    state: Mutex<State>,
    changed: Notify,
}

#[derive(Debug, Default)]
struct State {
    /// The next open's number.
    next_open: u64,
    /// The opens under way, by number, and the document of each.
    opening: BTreeSet<u64>,
    opening_uris: HashMap<String, u64>,
    /// The next waiting message's number, and the one whose turn it is.
    next_ticket: u64,
    turn: u64,
}

/// Where a message waits: its turn, and the opens that came before it.
#[derive(Clone, Copy, Debug)]
struct Ticket {
    number: u64,
    opens_before: u64,
}

impl Order {
    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// An open of `uri` begins: its number, or `None` when `uri` is being
    /// opened already (the second open then waits its turn, and nothing
    /// after it starts until it is done: the two keep their order).
    fn begin_open(&self, uri: &str) -> Option<u64> {
        let mut state = self.lock();
        if state.opening_uris.contains_key(uri) {
            return None;
        }
        let number = state.next_open;
        state.next_open += 1;
        state.opening.insert(number);
        state.opening_uris.insert(uri.to_owned(), number);
        Some(number)
    }

    /// The open of `uri` has put its document in the world (or given up):
    /// the messages after it may go on. Called by the `didOpen` handler as
    /// soon as the document is in, and again when the open ends.
    pub fn opened(&self, uri: &Uri) {
        let mut state = self.lock();
        if let Some(number) = state.opening_uris.remove(uri.as_str()) {
            state.opening.remove(&number);
        }
        drop(state);
        self.changed.notify_waiters();
    }

    fn end_open(&self, number: u64) {
        let mut state = self.lock();
        if state.opening.remove(&number) {
            state.opening_uris.retain(|_, n| *n != number);
            drop(state);
            self.changed.notify_waiters();
        }
    }

    /// A message other than an open came: `None` when it may start now (no
    /// open under way, nobody waiting), else its place in the queue.
    fn ticket(&self) -> Option<Ticket> {
        let mut state = self.lock();
        if state.opening.is_empty() && state.turn == state.next_ticket {
            return None;
        }
        let ticket = Ticket {
            number: state.next_ticket,
            opens_before: state.next_open,
        };
        state.next_ticket += 1;
        Some(ticket)
    }

    fn may_start(&self, ticket: Ticket) -> bool {
        let state = self.lock();
        state.turn == ticket.number
            && state
                .opening
                .first()
                .is_none_or(|&first| first >= ticket.opens_before)
    }

    async fn wait_for_turn(&self, ticket: Ticket) {
        loop {
            let notified = self.changed.notified();
            tokio::pin!(notified);
            notified.as_mut().enable();
            if self.may_start(ticket) {
                return;
            }
            notified.await;
        }
    }

    /// Runs `message` when `ticket`'s turn comes, all of it before the
    /// next message's turn.
    async fn whole_in_turn<F: Future>(&self, ticket: Ticket, message: F) -> F::Output {
        self.wait_for_turn(ticket).await;
        let output = message.await;
        self.next_turn();
        output
    }

    fn next_turn(&self) {
        self.lock().turn += 1;
        self.changed.notify_waiters();
    }

    /// Runs `message` when `ticket`'s turn comes: its first step, then
    /// the next message's turn, then the rest of it.
    async fn in_turn<F: Future>(&self, ticket: Ticket, message: F) -> F::Output {
        self.wait_for_turn(ticket).await;
        let mut message = std::pin::pin!(message);
        let first = std::future::poll_fn(|cx| Poll::Ready(message.as_mut().poll(cx))).await;
        self.next_turn();
        match first {
            Poll::Ready(output) => output,
            Poll::Pending => message.await,
        }
    }
}

/// The server's service, with [`Order`] kept between its messages.
pub struct Ordered<S> {
    inner: S,
    order: Arc<Order>,
}

impl<S> Ordered<S> {
    pub fn new(inner: S, order: Arc<Order>) -> Ordered<S> {
        Ordered { inner, order }
    }
}

type Answer<E> = Pin<Box<dyn Future<Output = Result<Option<Response>, E>> + Send>>;

impl<S> Service<Request> for Ordered<S>
where
    S: Service<Request, Response = Option<Response>>,
    S::Future: Send + 'static,
    S::Error: Send + 'static,
{
    type Response = Option<Response>;
    type Error = S::Error;
    type Future = Answer<S::Error>;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), Self::Error>> {
        self.inner.poll_ready(cx)
    }

    fn call(&mut self, request: Request) -> Self::Future {
        let uri = opened_uri(&request);
        let opening = uri.as_deref().and_then(|uri| self.order.begin_open(uri));
        // The handler's future is made here, in the order messages come;
        // it does nothing until polled.
        let message = self.inner.call(request);
        let order = self.order.clone();
        if let Some(number) = opening {
            return Box::pin(async move {
                let answer = message.await;
                order.end_open(number);
                answer
            });
        }
        match order.ticket() {
            None => Box::pin(message),
            // A second open of a document being opened: nothing after it
            // starts until it is done, as before opens ran side by side.
            Some(ticket) if uri.is_some() => {
                Box::pin(async move { order.whole_in_turn(ticket, message).await })
            }
            Some(ticket) => Box::pin(async move { order.in_turn(ticket, message).await }),
        }
    }
}

/// The document a `didOpen` opens.
fn opened_uri(request: &Request) -> Option<String> {
    if request.method() != "textDocument/didOpen" || request.id().is_some() {
        return None;
    }
    Some(
        request.params()?["textDocument"]["uri"]
            .as_str()?
            .to_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uri(name: &str) -> Uri {
        format!("file:///w/{name}").parse().expect("a URI")
    }

    #[test]
    fn nothing_waits_without_an_open_under_way() {
        let order = Order::default();
        assert!(order.ticket().is_none());
        let open = order.begin_open("file:///w/a.rsm").expect("a number");
        let ticket = order.ticket().expect("waits for the open");
        assert!(!order.may_start(ticket));
        order.end_open(open);
        assert!(order.may_start(ticket));
    }

    #[test]
    fn a_message_waits_only_for_the_opens_before_it_and_its_turn() {
        let order = Order::default();
        let a = order.begin_open("file:///w/a.rsm").expect("a number");
        let first = order.ticket().expect("waits");
        let b = order.begin_open("file:///w/b.rsm").expect("a number");
        let second = order.ticket().expect("waits");
        order.opened(&uri("a.rsm"));
        // `b` came after `first`: it does not hold it back.
        assert!(order.may_start(first));
        // `second` waits for `b` and for `first`'s turn.
        assert!(!order.may_start(second));
        order.end_open(b);
        assert!(!order.may_start(second));
        order.next_turn();
        assert!(order.may_start(second));
        order.next_turn();
        // Ending an open twice changes nothing; nobody waits now.
        order.end_open(a);
        assert!(order.ticket().is_none());
    }

    #[test]
    fn a_second_open_of_one_document_waits_its_turn() {
        let order = Order::default();
        assert!(order.begin_open("file:///w/a.rsm").is_some());
        assert!(order.begin_open("file:///w/a.rsm").is_none());
        assert!(order.begin_open("file:///w/b.rsm").is_some());
    }

    #[tokio::test]
    async fn a_whole_turn_holds_the_next_message_until_it_ends() {
        let order = Arc::new(Order::default());
        let open = order.begin_open("file:///w/a.rsm").expect("a number");
        let again = order.ticket().expect("waits");
        let after = order.ticket().expect("waits");
        let (release, released) = tokio::sync::oneshot::channel::<()>();
        let second_open = tokio::spawn({
            let order = order.clone();
            async move {
                order
                    .whole_in_turn(again, async move {
                        released.await.expect("released");
                    })
                    .await;
            }
        });
        order.end_open(open);
        tokio::task::yield_now().await;
        // The second open has its turn but has not ended: `after` waits.
        assert!(!order.may_start(after));
        release.send(()).expect("sends");
        second_open.await.expect("ends");
        assert!(order.may_start(after));
    }

    #[tokio::test]
    async fn waiting_messages_start_in_the_order_they_came() {
        let order = Arc::new(Order::default());
        let open = order.begin_open("file:///w/a.rsm").expect("a number");
        let started = Arc::new(Mutex::new(Vec::new()));
        let mut tasks = Vec::new();
        for i in 0..5 {
            let ticket = order.ticket().expect("waits");
            let (order, started) = (order.clone(), started.clone());
            tasks.push(tokio::spawn(async move {
                order
                    .in_turn(ticket, async move {
                        started.lock().expect("a lock").push(i);
                    })
                    .await;
            }));
        }
        tokio::task::yield_now().await;
        assert!(started.lock().expect("a lock").is_empty());
        order.end_open(open);
        for task in tasks {
            task.await.expect("ends");
        }
        assert_eq!(*started.lock().expect("a lock"), vec![0, 1, 2, 3, 4]);
        assert!(order.ticket().is_none());
    }
}
