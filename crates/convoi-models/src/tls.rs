//! The TLS crypto provider of the HTTP clients.

/// Installs rustls' `ring` provider as the process default, once; a
/// provider installed before (by this crate, convoi-models or the binary)
/// stays. reqwest is built without a provider of its own
/// (`rustls-no-provider`) and refuses to build a client without one.
///
/// rustls 0.23.48 deprecates `ring` for lacking post-quantum key exchange
/// (X25519MLKEM768): TLS here uses X25519, P-256 and P-384. The trade
/// against aws-lc-rs (its C build was the longest step of a fresh release
/// build) is in docs/supply-chain.md.
#[allow(deprecated)]
pub(crate) fn install_provider() {
    if rustls::crypto::CryptoProvider::get_default().is_none() {
        // Err only when another thread installed one in between: that one is used.
        let _ = rustls::crypto::ring::default_provider().install_default();
    }
}
