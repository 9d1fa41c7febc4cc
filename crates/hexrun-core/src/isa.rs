//! Runtime instruction-set dispatch: the hot parts of a step (an RK4 step with its last stage and
//! guards, a guard evaluation, an event's location) are compiled three times, for AVX-512,
//! AVX2 + FMA and the x86-64 baseline, and the best one the CPU has runs. The legs are computed
//! as lanes of 8-wide arrays, which each clone vectorises to its own width.
//!
//! All clones give the same bits: Rust never contracts `a * b + c` into a fused multiply-add
//! (and the engine calls no `mul_add`), every lane operation is an IEEE operation (+, −, ×, ÷,
//! √, comparisons, selects) whatever the vector width, and the sums across legs stay in leg
//! order. `tests/isa.rs` checks it on rollouts.

use std::cell::Cell;

/// An instruction-set level the engine's hot paths are compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Isa {
    /// The x86-64 baseline (SSE2), or the only build on other architectures.
    Baseline,
    /// AVX2 with FMA (fused multiply-adds are never emitted: they would change the bits).
    Avx2,
    /// AVX-512 (F, VL, DQ) on top of AVX2.
    Avx512,
}

impl Isa {
    /// Every level, lowest first.
    pub const ALL: [Isa; 3] = [Isa::Baseline, Isa::Avx2, Isa::Avx512];

    /// The best level this CPU supports.
    pub fn detected() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
                && std::arch::is_x86_feature_detected!("avx512dq")
                && std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                return Isa::Avx2;
            }
        }
        Isa::Baseline
    }

    /// The name: "baseline", "avx2" or "avx512".
    pub fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }
}

thread_local! {
    /// The level in use on this thread: 0 not chosen yet, else 1 + the index in `Isa::ALL`.
    static LEVEL: Cell<u8> = const { Cell::new(0) };
}

/// The level the engine's hot paths use on the calling thread: [`Isa::detected`] unless
/// [`force`] chose another.
#[inline]
pub fn current() -> Isa {
    let l = LEVEL.with(Cell::get);
    if l != 0 {
        return Isa::ALL[usize::from(l - 1)];
    }
    let d = Isa::detected();
    LEVEL.with(|c| c.set(level_code(d)));
    d
}

fn level_code(isa: Isa) -> u8 {
    match isa {
        Isa::Baseline => 1,
        Isa::Avx2 => 2,
        Isa::Avx512 => 3,
    }
}

/// Makes the calling thread's simulators use `isa` (capped at what the CPU supports) or, with
/// `None`, the detected level again; returns the level now in use. Results do not depend on it
/// (the point of the tests that call it); only the speed does.
pub fn force(isa: Option<Isa>) -> Isa {
    let d = Isa::detected();
    let want = isa.map_or(d, |i| if level_code(i) <= level_code(d) { i } else { d });
    LEVEL.with(|c| c.set(level_code(want)));
    want
}

/// Defines `$vis fn $name(&self, args) -> ret` (or `&mut self`) on `Simulator` that runs `$imp`
/// (an `#[inline(always)]` method with the same arguments) compiled for the thread's [`current`]
/// level: every `#[inline(always)]` callee is compiled into each clone.
macro_rules! dispatched {
    ($(#[$m:meta])* $vis:vis fn $name:ident(&self $(, $arg:ident: $ty:ty)* $(,)?) -> $ret:ty => $imp:ident) => {
        $crate::isa::dispatched! { @clones [$(#[$m])*] $vis $name [&] ($($arg: $ty),*) -> $ret => $imp }
    };
    ($(#[$m:meta])* $vis:vis fn $name:ident(&mut self $(, $arg:ident: $ty:ty)* $(,)?) -> $ret:ty => $imp:ident) => {
        $crate::isa::dispatched! { @clones [$(#[$m])*] $vis $name [&mut] ($($arg: $ty),*) -> $ret => $imp }
    };
    // The method and its clones, the receiver being `$($recv)* self`.
    (@clones [$($attr:tt)*] $vis:vis $name:ident [$($recv:tt)*] ($($arg:ident: $ty:ty),*) -> $ret:ty => $imp:ident) => {
        $($attr)*
        $vis fn $name($($recv)* self $(, $arg: $ty)*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma")]
                unsafe fn avx512(s: $($recv)* Simulator $(, $arg: $ty)*) -> $ret {
                    s.$imp($($arg),*)
                }
                #[target_feature(enable = "avx2,fma")]
                unsafe fn avx2(s: $($recv)* Simulator $(, $arg: $ty)*) -> $ret {
                    s.$imp($($arg),*)
                }
                match crate::isa::current() {
                    // SAFETY: `current` never returns a level the CPU lacks.
                    crate::isa::Isa::Avx512 => return unsafe { avx512(self $(, $arg)*) },
                    // SAFETY: as above.
                    crate::isa::Isa::Avx2 => return unsafe { avx2(self $(, $arg)*) },
                    crate::isa::Isa::Baseline => {}
                }
            }
            self.$imp($($arg),*)
        }
    };
}
pub(crate) use dispatched;
