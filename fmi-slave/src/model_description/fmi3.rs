//! The FMI 3.0 `modelDescription.xml` of a [`Description`]: the same variables with FMI 3.0's
//! type elements (`Float64`, `Int32`, `Boolean`, `Enumeration`), the independent variable
//! `time`, the choices as `EnumerationType`s, and `ModelStructure` by value reference.

use super::{Description, Kind, TIME_VALUE_REFERENCE, escape};

impl Description<'_> {
    pub fn fmi3_xml(&self) -> String {
        let mut x = String::new();
        self.prologue(&mut x, "3.0", "instantiationToken", "");
        self.fmi3_co_simulation(&mut x);
        self.definitions(&mut x, &self.type_definitions(), "status fmi3");
        x.push_str("  <ModelVariables>\n");
        x.push_str(&format!(
            "    <Float64 name=\"time\" valueReference=\"{TIME_VALUE_REFERENCE}\" \
             description=\"Simulation time\" causality=\"independent\" variability=\"continuous\" unit=\"s\"/>\n"
        ));
        for v in &self.variables {
            let (type_name, declared) = match v.element.kind {
                Kind::Real => ("Float64", String::new()),
                Kind::Integer => ("Int32", String::new()),
                Kind::Boolean => ("Boolean", String::new()),
                Kind::Enumeration(name) => ("Enumeration", format!(" declaredType=\"{name}\"")),
            };
            x.push_str(&format!(
                "    <{type_name} {}{declared}{}/>\n",
                v.common_attributes(&v.description),
                v.element.attributes()
            ));
        }
        x.push_str("  </ModelVariables>\n");
        self.fmi3_model_structure(&mut x);
        x
    }

    fn fmi3_co_simulation(&self, x: &mut String) {
        x.push_str(&format!(
            "  <CoSimulation modelIdentifier=\"{}\" needsExecutionTool=\"false\" \
             canBeInstantiatedOnlyOncePerProcess=\"false\" canGetAndSetFMUState=\"true\" \
             canSerializeFMUState=\"true\" providesDirectionalDerivatives=\"false\" \
             providesAdjointDerivatives=\"false\" providesPerElementDependencies=\"false\" \
             canHandleVariableCommunicationStepSize=\"true\" maxOutputDerivativeOrder=\"0\" \
             providesIntermediateUpdate=\"false\" mightReturnEarlyFromDoStep=\"false\" \
             canReturnEarlyAfterIntermediateUpdate=\"false\" hasEventMode=\"false\" \
             providesEvaluateDiscreteStates=\"false\"/>\n",
            self.model_identifier
        ));
    }

    fn type_definitions(&self) -> String {
        if self.enumerations.is_empty() {
            return String::new();
        }
        let mut x = String::from("  <TypeDefinitions>\n");
        for e in &self.enumerations {
            x.push_str(&format!("    <EnumerationType name=\"{}\">\n", e.name));
            for (i, (name, description)) in e.items.iter().enumerate() {
                x.push_str(&format!(
                    "      <Item name=\"{}\" value=\"{}\" description=\"{}\"/>\n",
                    escape(name),
                    i + 1,
                    escape(description)
                ));
            }
            x.push_str("    </EnumerationType>\n");
        }
        x.push_str("  </TypeDefinitions>\n");
        x
    }

    fn fmi3_model_structure(&self, x: &mut String) {
        let vr_of = |index: usize| self.variables[index - 1].value_reference;
        x.push_str("  <ModelStructure>\n");
        for o in &self.outputs {
            let deps = self.dependencies(o, |k| vr_of(k).to_string());
            x.push_str(&format!(
                "    <Output valueReference=\"{}\"{deps}/>\n",
                vr_of(o.index)
            ));
        }
        // Every output is `initial="calculated"`; without a `dependencies` attribute each
        // depends on all knowns (inputs and exact parameters).
        for o in &self.outputs {
            x.push_str(&format!(
                "    <InitialUnknown valueReference=\"{}\"/>\n",
                vr_of(o.index)
            ));
        }
        x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    }
}
