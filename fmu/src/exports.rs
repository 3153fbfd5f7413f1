//! Every function of the FMI 3.0 C API (`fmi3Functions.h`), exported unmangled from the
//! shared library. The Co-Simulation ones drive an [`Instance`]; the others (Model Exchange,
//! Scheduled Execution, event mode, clocks, FMU state, derivatives, types other than Float64)
//! return `fmi3Error` and log why. A panic is caught and reported as `fmi3Fatal`.

use crate::INSTANTIATION_TOKEN;
use crate::instance::{Instance, Refused};
use crate::logger::{Category, LogMessageCallback, Logger};
use model::Params;
use std::ffi::{CStr, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

/// `fmi3OK`.
pub const OK: c_int = 0;
/// `fmi3Warning`.
pub const WARNING: c_int = 1;
/// `fmi3Error`.
pub const ERROR: c_int = 3;
/// `fmi3Fatal`.
pub const FATAL: c_int = 4;

/// `fmi3ValueReference`.
type ValueReference = u32;

/// What an `fmi3Instance` points to.
struct Component {
    logger: Logger,
    instance: Instance,
}

/// The name of the parameter file in the FMU's `resources/` folder.
pub const PARAMS_RESOURCE: &str = "params.toml";

/// # Safety
/// `text` is NULL or a NUL-terminated string.
unsafe fn text(text: *const c_char) -> Option<String> {
    // SAFETY: by the caller's contract.
    (!text.is_null()).then(|| unsafe { CStr::from_ptr(text) }.to_string_lossy().into_owned())
}

/// # Safety
/// `pointer` is NULL or points to `len` readable values.
unsafe fn slice<'a, T>(pointer: *const T, len: usize) -> Option<&'a [T]> {
    if len == 0 {
        Some(&[])
    } else if pointer.is_null() {
        None
    } else {
        // SAFETY: by the caller's contract.
        Some(unsafe { std::slice::from_raw_parts(pointer, len) })
    }
}

/// Runs `body` on the component behind `instance`, logging a refusal as `fmi3Error` under the
/// name of `call` and a panic as `fmi3Fatal`.
fn with_component(
    instance: *mut c_void,
    call: &str,
    body: impl FnOnce(&mut Component) -> Result<c_int, Refused>,
) -> c_int {
    if instance.is_null() {
        return ERROR;
    }
    // SAFETY: a non-NULL instance is one that fmi3InstantiateCoSimulation returned and that
    // fmi3FreeInstance has not freed (the importer's contract); calls on one instance are not
    // concurrent (FMI 3.0, 2.2.2).
    let component = unsafe { &mut *instance.cast::<Component>() };
    match catch_unwind(AssertUnwindSafe(|| body(component))) {
        Ok(Ok(status)) => status,
        Ok(Err(refused)) => {
            component.logger.log(Category::Error, &format!("{call}: {refused}"));
            ERROR
        }
        Err(_) => {
            component.logger.log(Category::Error, &format!("{call}: internal error (panic)"));
            FATAL
        }
    }
}

/// Runs the mode change `change` of `call` and logs `event` under `logEvents`.
fn change_mode(
    instance: *mut c_void,
    call: &str,
    change: impl FnOnce(&mut Instance) -> Result<(), Refused>,
    event: &str,
) -> c_int {
    with_component(instance, call, |c| {
        change(&mut c.instance)?;
        c.logger.log(Category::Events, event);
        Ok(OK)
    })
}

/// Refuses `call`, which this FMU does not provide, with `reason`.
fn unsupported(instance: *mut c_void, call: &str, reason: &str) -> c_int {
    with_component(instance, call, |_| Err(Refused(format!("not supported: {reason}"))))
}

/// `fmi3GetVersion`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// `fmi3SetDebugLogging`.
///
/// # Safety
/// `categories` points to `n_categories` NUL-terminated strings.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: *mut c_void,
    logging_on: bool,
    n_categories: usize,
    categories: *const *const c_char,
) -> c_int {
    with_component(instance, "fmi3SetDebugLogging", |c| {
        // SAFETY: by the function's contract.
        let names = unsafe { slice(categories, n_categories) }
            .ok_or_else(|| Refused("categories is NULL".into()))?;
        // SAFETY: each entry is a NUL-terminated string.
        let names: Vec<String> = names.iter().filter_map(|&n| unsafe { text(n) }).collect();
        c.logger.set_debug_logging(logging_on, &names).map_err(Refused)?;
        Ok(OK)
    })
}

/// `fmi3InstantiateCoSimulation`: reads the robot parameters from the FMU's
/// `resources/params.toml`; refuses event mode and a wrong instantiation token.
///
/// # Safety
/// The strings are NULL or NUL-terminated; the callback and environment stay valid until
/// `fmi3FreeInstance`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    _early_return_allowed: bool,
    _required_intermediate_variables: *const ValueReference,
    _n_required_intermediate_variables: usize,
    instance_environment: *mut c_void,
    log_message: LogMessageCallback,
    _intermediate_update: *const c_void,
) -> *mut c_void {
    // SAFETY: by the function's contract.
    let name = unsafe { text(instance_name) }.unwrap_or_else(|| "ballbot_plant".into());
    let logger = Logger::new(instance_environment, log_message, name, logging_on);
    // SAFETY: by the function's contract.
    let (token, resources) = unsafe { (text(instantiation_token), text(resource_path)) };
    match catch_unwind(|| instantiate(token, resources, event_mode_used)) {
        Ok(Ok(instance)) => {
            logger.log(Category::Events, "instantiated (Co-Simulation)");
            Box::into_raw(Box::new(Component { logger, instance })).cast()
        }
        Ok(Err(refused)) => {
            logger.log(Category::Error, &format!("fmi3InstantiateCoSimulation: {refused}"));
            std::ptr::null_mut()
        }
        Err(_) => {
            logger.log(Category::Error, "fmi3InstantiateCoSimulation: internal error (panic)");
            std::ptr::null_mut()
        }
    }
}

fn instantiate(
    token: Option<String>,
    resources: Option<String>,
    event_mode_used: bool,
) -> Result<Instance, Refused> {
    if token.as_deref() != Some(INSTANTIATION_TOKEN) {
        return Err(Refused(format!(
            "instantiation token {token:?} is not this FMU's {INSTANTIATION_TOKEN:?}"
        )));
    }
    if event_mode_used {
        return Err(Refused("eventModeUsed: this FMU has no event mode".into()));
    }
    let resources = resources
        .ok_or_else(|| Refused("resourcePath is NULL: the FMU needs its resources".into()))?;
    let file = Path::new(&resources).join(PARAMS_RESOURCE);
    let params = std::fs::read_to_string(&file)
        .map_err(|e| Refused(format!("cannot read {}: {e}", file.display())))
        .and_then(|toml| {
            Params::from_toml_str(&toml).map_err(|e| Refused(format!("in {}: {e}", file.display())))
        })?;
    Ok(Instance::new(&params))
}

/// Exports the instantiation functions of the interfaces this FMU does not have: each logs
/// that the FMU is Co-Simulation only and returns NULL.
macro_rules! other_interfaces {
    ($($name:ident $interface:literal ($($arg:ident: $ty:ty),*);)*) => {$(
        #[doc = concat!("`", stringify!($name), "`: refused, this FMU is Co-Simulation only.")]
        ///
        /// # Safety
        /// As [`fmi3InstantiateCoSimulation`].
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            instance_name: *const c_char,
            _instantiation_token: *const c_char,
            _resource_path: *const c_char,
            _visible: bool,
            _logging_on: bool,
            instance_environment: *mut c_void,
            log_message: LogMessageCallback,
            $($arg: $ty),*
        ) -> *mut c_void {
            // SAFETY: by the function's contract.
            unsafe { refuse_instantiation(instance_name, instance_environment, log_message, $interface) }
        }
    )*};
}

other_interfaces! {
    fmi3InstantiateModelExchange "Model Exchange" ();
    fmi3InstantiateScheduledExecution "Scheduled Execution" (_clock_update: *const c_void,
        _lock_preemption: *const c_void, _unlock_preemption: *const c_void);
}

/// # Safety
/// As [`fmi3InstantiateCoSimulation`].
unsafe fn refuse_instantiation(
    instance_name: *const c_char,
    instance_environment: *mut c_void,
    log_message: LogMessageCallback,
    interface: &str,
) -> *mut c_void {
    // SAFETY: by the caller's contract.
    let name = unsafe { text(instance_name) }.unwrap_or_else(|| "ballbot_plant".into());
    let logger = Logger::new(instance_environment, log_message, name, false);
    logger.log(Category::Error, &format!("this FMU is Co-Simulation only, not {interface}"));
    std::ptr::null_mut()
}

/// `fmi3FreeInstance`.
///
/// # Safety
/// `instance` is NULL or was returned by [`fmi3InstantiateCoSimulation`] and not freed yet.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(instance: *mut c_void) {
    if !instance.is_null() {
        // SAFETY: by the function's contract, the pointer came from Box::into_raw.
        drop(unsafe { Box::from_raw(instance.cast::<Component>()) });
    }
}

/// `fmi3EnterInitializationMode` (tolerance and stop time are not used: the step is fixed).
#[unsafe(no_mangle)]
pub extern "C" fn fmi3EnterInitializationMode(
    instance: *mut c_void,
    _tolerance_defined: bool,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: bool,
    _stop_time: f64,
) -> c_int {
    let event = format!("initialization mode at t = {start_time} s");
    change_mode(
        instance,
        "fmi3EnterInitializationMode",
        |i| i.enter_initialization(start_time),
        &event,
    )
}

/// `fmi3ExitInitializationMode`: validates parameters and start state; then step mode.
#[unsafe(no_mangle)]
pub extern "C" fn fmi3ExitInitializationMode(instance: *mut c_void) -> c_int {
    change_mode(instance, "fmi3ExitInitializationMode", Instance::exit_initialization, "step mode")
}

/// `fmi3EnterEventMode`: refused, no event mode.
#[unsafe(no_mangle)]
pub extern "C" fn fmi3EnterEventMode(instance: *mut c_void) -> c_int {
    unsupported(instance, "fmi3EnterEventMode", "this FMU has no event mode")
}

/// `fmi3Terminate`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi3Terminate(instance: *mut c_void) -> c_int {
    change_mode(instance, "fmi3Terminate", Instance::terminate, "terminated")
}

/// `fmi3Reset`: back to the start values, instantiated.
#[unsafe(no_mangle)]
pub extern "C" fn fmi3Reset(instance: *mut c_void) -> c_int {
    change_mode(
        instance,
        "fmi3Reset",
        |i| {
            i.reset();
            Ok(())
        },
        "reset",
    )
}

/// `fmi3GetFloat64` (scalars: one value per reference).
///
/// # Safety
/// `references` holds `n_references` entries and `values` room for `n_values`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: *mut c_void,
    references: *const ValueReference,
    n_references: usize,
    values: *mut f64,
    n_values: usize,
) -> c_int {
    with_component(instance, "fmi3GetFloat64", |c| {
        // SAFETY: by the function's contract.
        let references = unsafe { scalar_references(references, n_references, n_values) }?;
        for (i, &reference) in references.iter().enumerate() {
            let value = c.instance.get(reference)?;
            // SAFETY: `values` has room for n_values == n_references entries.
            unsafe { *values.add(i) = value };
        }
        Ok(OK)
    })
}

/// `fmi3SetFloat64` (scalars: one value per reference).
///
/// # Safety
/// `references` holds `n_references` entries and `values` `n_values`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: *mut c_void,
    references: *const ValueReference,
    n_references: usize,
    values: *const f64,
    n_values: usize,
) -> c_int {
    with_component(instance, "fmi3SetFloat64", |c| {
        // SAFETY: by the function's contract.
        let references = unsafe { scalar_references(references, n_references, n_values) }?;
        // SAFETY: by the function's contract.
        let values =
            unsafe { slice(values, n_values) }.ok_or_else(|| Refused("values is NULL".into()))?;
        for (&reference, &value) in references.iter().zip(values) {
            c.instance.set(reference, value)?;
        }
        Ok(OK)
    })
}

/// The references of a getter or setter of scalars, checked against the number of values.
///
/// # Safety
/// `references` holds `n_references` entries.
unsafe fn scalar_references<'a>(
    references: *const ValueReference,
    n_references: usize,
    n_values: usize,
) -> Result<&'a [ValueReference], Refused> {
    if n_values != n_references {
        return Err(Refused(format!(
            "{n_values} values for {n_references} value references: every variable is a scalar"
        )));
    }
    // SAFETY: by the caller's contract.
    unsafe { slice(references, n_references) }
        .ok_or_else(|| Refused("valueReferences is NULL".into()))
}

/// Refuses a getter or setter of `type_name`: every variable of this FMU is a Float64, so only
/// an empty list of references is accepted.
///
/// # Safety
/// `references` holds `n_references` entries.
unsafe fn no_variables_of_type(
    instance: *mut c_void,
    call: &str,
    type_name: &str,
    references: *const ValueReference,
    n_references: usize,
) -> c_int {
    with_component(instance, call, |_| {
        // SAFETY: by the caller's contract.
        match unsafe { slice(references, n_references) }.and_then(|r| r.first()) {
            None => Ok(OK),
            Some(reference) => Err(Refused(format!(
                "value reference {reference} is not a {type_name}: every variable of this FMU is \
                 a Float64"
            ))),
        }
    })
}

/// Exports getters and setters of types this FMU has no variable of: each accepts an empty
/// list of references and refuses any other.
macro_rules! no_variables {
    ($($name:ident $type_name:literal ($($arg:ident: $ty:ty),*);)*) => {$(
        #[doc = concat!("`", stringify!($name), "`: this FMU has no ", $type_name, " variable.")]
        ///
        /// # Safety
        /// `references` holds `n_references` entries.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            instance: *mut c_void,
            references: *const ValueReference,
            n_references: usize,
            $($arg: $ty),*
        ) -> c_int {
            // SAFETY: by the function's contract.
            unsafe {
                no_variables_of_type(instance, stringify!($name), $type_name, references, n_references)
            }
        }
    )*};
}

no_variables! {
    fmi3GetFloat32 "Float32" (_values: *mut f32, _n_values: usize);
    fmi3SetFloat32 "Float32" (_values: *const f32, _n_values: usize);
    fmi3GetInt8 "Int8" (_values: *mut i8, _n_values: usize);
    fmi3SetInt8 "Int8" (_values: *const i8, _n_values: usize);
    fmi3GetUInt8 "UInt8" (_values: *mut u8, _n_values: usize);
    fmi3SetUInt8 "UInt8" (_values: *const u8, _n_values: usize);
    fmi3GetInt16 "Int16" (_values: *mut i16, _n_values: usize);
    fmi3SetInt16 "Int16" (_values: *const i16, _n_values: usize);
    fmi3GetUInt16 "UInt16" (_values: *mut u16, _n_values: usize);
    fmi3SetUInt16 "UInt16" (_values: *const u16, _n_values: usize);
    fmi3GetInt32 "Int32" (_values: *mut i32, _n_values: usize);
    fmi3SetInt32 "Int32" (_values: *const i32, _n_values: usize);
    fmi3GetUInt32 "UInt32" (_values: *mut u32, _n_values: usize);
    fmi3SetUInt32 "UInt32" (_values: *const u32, _n_values: usize);
    fmi3GetInt64 "Int64" (_values: *mut i64, _n_values: usize);
    fmi3SetInt64 "Int64" (_values: *const i64, _n_values: usize);
    fmi3GetUInt64 "UInt64" (_values: *mut u64, _n_values: usize);
    fmi3SetUInt64 "UInt64" (_values: *const u64, _n_values: usize);
    fmi3GetBoolean "Boolean" (_values: *mut bool, _n_values: usize);
    fmi3SetBoolean "Boolean" (_values: *const bool, _n_values: usize);
    fmi3GetString "String" (_values: *mut *const c_char, _n_values: usize);
    fmi3SetString "String" (_values: *const *const c_char, _n_values: usize);
    fmi3GetBinary "Binary" (_sizes: *mut usize, _values: *mut *const u8, _n_values: usize);
    fmi3SetBinary "Binary" (_sizes: *const usize, _values: *const *const u8, _n_values: usize);
    fmi3GetClock "Clock" (_values: *mut bool);
    fmi3SetClock "Clock" (_values: *const bool);
}

/// `fmi3DoStep`: a whole number of fixed internal steps with the inputs held; never returns
/// early, never asks for event handling or termination.
///
/// # Safety
/// The four output pointers are NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DoStep(
    instance: *mut c_void,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> c_int {
    with_component(instance, "fmi3DoStep", |c| {
        let result = c.instance.do_step(current_communication_point, communication_step_size);
        let reached = c.instance.time();
        // SAFETY: by the function's contract.
        unsafe {
            for flag in [event_handling_needed, terminate_simulation, early_return] {
                if !flag.is_null() {
                    *flag = false;
                }
            }
            if !last_successful_time.is_null() {
                *last_successful_time = reached;
            }
        }
        result.map(|_| OK)
    })
}

/// Exports functions this FMU does not provide: each logs `reason` and returns `fmi3Error`.
macro_rules! not_provided {
    ($($name:ident($($arg:ident: $ty:ty),*) $reason:literal;)*) => {$(
        #[doc = concat!("`", stringify!($name), "`: not provided (", $reason, ").")]
        #[unsafe(no_mangle)]
        pub extern "C" fn $name(instance: *mut c_void, $($arg: $ty),*) -> c_int {
            unsupported(instance, stringify!($name), $reason)
        }
    )*};
}

not_provided! {
    fmi3GetNumberOfVariableDependencies(_reference: ValueReference, _n: *mut usize)
        "the model structure lists no dependencies";
    fmi3GetVariableDependencies(_dependent: ValueReference, _element_of_dependent: *mut usize,
        _independents: *mut ValueReference, _element_of_independents: *mut usize,
        _kinds: *mut c_int, _n: usize) "the model structure lists no dependencies";
    fmi3GetFMUState(_state: *mut *mut c_void) "canGetAndSetFMUState is false";
    fmi3SetFMUState(_state: *mut c_void) "canGetAndSetFMUState is false";
    fmi3FreeFMUState(_state: *mut *mut c_void) "canGetAndSetFMUState is false";
    fmi3SerializedFMUStateSize(_state: *mut c_void, _size: *mut usize)
        "canSerializeFMUState is false";
    fmi3SerializeFMUState(_state: *mut c_void, _bytes: *mut u8, _size: usize)
        "canSerializeFMUState is false";
    fmi3DeserializeFMUState(_bytes: *const u8, _size: usize, _state: *mut *mut c_void)
        "canSerializeFMUState is false";
    fmi3GetDirectionalDerivative(_unknowns: *const ValueReference, _n_unknowns: usize,
        _knowns: *const ValueReference, _n_knowns: usize, _seed: *const f64, _n_seed: usize,
        _sensitivity: *mut f64, _n_sensitivity: usize) "providesDirectionalDerivatives is false";
    fmi3GetAdjointDerivative(_unknowns: *const ValueReference, _n_unknowns: usize,
        _knowns: *const ValueReference, _n_knowns: usize, _seed: *const f64, _n_seed: usize,
        _sensitivity: *mut f64, _n_sensitivity: usize) "providesAdjointDerivatives is false";
    fmi3EnterConfigurationMode() "the FMU has no structural parameter";
    fmi3ExitConfigurationMode() "the FMU has no structural parameter";
    fmi3GetIntervalDecimal(_references: *const ValueReference, _n: usize, _intervals: *mut f64,
        _qualifiers: *mut c_int) "the FMU has no clock";
    fmi3GetIntervalFraction(_references: *const ValueReference, _n: usize, _counters: *mut u64,
        _resolutions: *mut u64, _qualifiers: *mut c_int) "the FMU has no clock";
    fmi3GetShiftDecimal(_references: *const ValueReference, _n: usize, _shifts: *mut f64)
        "the FMU has no clock";
    fmi3GetShiftFraction(_references: *const ValueReference, _n: usize, _counters: *mut u64,
        _resolutions: *mut u64) "the FMU has no clock";
    fmi3SetIntervalDecimal(_references: *const ValueReference, _n: usize,
        _intervals: *const f64) "the FMU has no clock";
    fmi3SetIntervalFraction(_references: *const ValueReference, _n: usize,
        _counters: *const u64, _resolutions: *const u64) "the FMU has no clock";
    fmi3SetShiftDecimal(_references: *const ValueReference, _n: usize, _shifts: *const f64)
        "the FMU has no clock";
    fmi3SetShiftFraction(_references: *const ValueReference, _n: usize,
        _counters: *const u64, _resolutions: *const u64) "the FMU has no clock";
    fmi3EvaluateDiscreteStates() "the FMU has no event mode";
    fmi3UpdateDiscreteStates(_update: *mut bool, _terminate: *mut bool,
        _nominals_changed: *mut bool, _values_changed: *mut bool, _next_event_defined: *mut bool,
        _next_event_time: *mut f64) "the FMU has no event mode";
    fmi3EnterStepMode() "step mode follows fmi3ExitInitializationMode: there is no event mode";
    fmi3GetOutputDerivatives(_references: *const ValueReference, _n: usize,
        _orders: *const i32, _values: *mut f64, _n_values: usize)
        "maxOutputDerivativeOrder is 0";
    fmi3ActivateModelPartition(_clock: ValueReference, _time: f64)
        "the FMU is not Scheduled Execution";
    fmi3EnterContinuousTimeMode() "the FMU is not Model Exchange";
    fmi3CompletedIntegratorStep(_no_set_state: bool, _enter_event_mode: *mut bool,
        _terminate: *mut bool) "the FMU is not Model Exchange";
    fmi3SetTime(_time: f64) "the FMU is not Model Exchange";
    fmi3SetContinuousStates(_states: *const f64, _n: usize) "the FMU is not Model Exchange";
    fmi3GetContinuousStateDerivatives(_derivatives: *mut f64, _n: usize)
        "the FMU is not Model Exchange";
    fmi3GetEventIndicators(_indicators: *mut f64, _n: usize) "the FMU is not Model Exchange";
    fmi3GetContinuousStates(_states: *mut f64, _n: usize) "the FMU is not Model Exchange";
    fmi3GetNominalsOfContinuousStates(_nominals: *mut f64, _n: usize)
        "the FMU is not Model Exchange";
    fmi3GetNumberOfEventIndicators(_n: *mut usize) "the FMU is not Model Exchange";
    fmi3GetNumberOfContinuousStates(_n: *mut usize) "the FMU is not Model Exchange";
}
