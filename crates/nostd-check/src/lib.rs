//! Fallback proof that the firmware crates are `no_std`, for machines where the bare-metal target
//! cannot be installed. Defining `#[panic_handler]` is only legal when nothing in the dependency
//! graph links `std` (which brings its own), so this crate fails to compile (E0152, duplicate lang
//! item `panic_impl`) as soon as `firmware-proto` or `firmware` pulls in `std`.
#![no_std]

pub use firmware;
pub use firmware_proto;

#[cfg(not(test))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    loop {
        core::hint::spin_loop();
    }
}
