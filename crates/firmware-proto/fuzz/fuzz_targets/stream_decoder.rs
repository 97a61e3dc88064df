//! Arbitrary bytes in arbitrary chunkings into the streaming decoder: it must not panic,
//! must make progress on every call, must keep its byte accounting total, must not depend
//! on the chunking, and every frame it accepts must re-encode and decode to itself.
#![no_main]

use firmware_proto::usb::MAX_USB_ENCODED_LEN;
use firmware_proto::{StreamDecoder, UsbFrame};
use libfuzzer_sys::fuzz_target;

fn check_frame(frame: &UsbFrame<'_>) {
    let mut wire = [0u8; MAX_USB_ENCODED_LEN];
    let n = frame
        .encode(&mut wire)
        .expect("an accepted frame re-encodes");
    let mut again = StreamDecoder::new();
    let mut input = &wire[..n];
    match again.feed(&mut input) {
        Some(Ok(f)) => assert_eq!(&f, frame),
        other => panic!("re-encoded frame did not decode: {other:?}"),
    }
    assert!(input.is_empty());
}

fn run(data: &[u8], chunk: usize) -> firmware_proto::DecoderStats {
    let mut decoder = StreamDecoder::new();
    for mut piece in data.chunks(chunk.max(1)) {
        loop {
            let before = piece.len();
            match decoder.feed(&mut piece) {
                None => {
                    assert!(piece.is_empty());
                    break;
                }
                Some(r) => {
                    assert!(piece.len() < before, "no progress");
                    if let Ok(frame) = r {
                        check_frame(&frame);
                    }
                }
            }
        }
    }
    let s = *decoder.stats();
    assert_eq!(
        s.bytes_received,
        s.bytes_accepted + s.bytes_discarded + decoder.pending_len() as u64
    );
    assert_eq!(s.bytes_received, data.len() as u64);
    s
}

fuzz_target!(|data: &[u8]| {
    let Some((&first, rest)) = data.split_first() else {
        return;
    };
    let chunked = run(rest, usize::from(first));
    let whole = run(rest, rest.len());
    assert_eq!(chunked, whole, "chunking changed the result");
});
